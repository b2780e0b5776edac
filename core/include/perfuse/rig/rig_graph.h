// perfuse/rig/rig_graph.h — the rig's blend as an op list that hosts turn into shading nodes (DESIGN
// "Hosts"), and a CPU interpreter of it, the reference the hosts' graphs are compared with.
//
// The graph computes H = B + H0 · S with B = Σ wi gi biasi and S = Σ wi gi scalei (Eq 4.15): texture
// fetches of the rig's maps (bilinear, pixel centres aligned, edges clamped: a host's linear texture
// filter with "extend"), weight inputs (the normalised weights of blend_weights.h, driven by the host's
// blend-shape weights), constants (the gains, scale0 = 1), multiplies and adds. Ops refer to earlier
// ops by index, so the list is already in evaluation order.
#pragma once

#include <map>
#include <string>
#include <vector>

#include "perfuse/image/map.h"
#include "perfuse/rig/blend_weights.h"
#include "perfuse/rig/rig.h"

namespace perfuse::rig {

enum class GraphOpKind { kTextureFetch, kWeightInput, kConstant, kMultiply, kAdd };
const char* graph_op_kind_name(GraphOpKind kind);  // "texture_fetch", "weight_input", "constant", …

struct GraphOp {
  GraphOpKind kind = GraphOpKind::kConstant;
  std::string texture;  // texture fetch: "h0", "neutral_bias", "<expression>.bias", "<expression>.scale"
  RigFile file;         // texture fetch: file and channel in the rig folder
  std::string weight;   // weight input: "neutral" or an expression name
  double value = 0;     // constant
  int a = -1, b = -1;   // multiply, add: operand op indices (< this op's index)
};

struct RigGraph {
  std::vector<GraphOp> ops;
  int output = -1;  // the op whose value is H
};

RigGraph rig_graph(const Rig& rig);

// Evaluates `graph` at the rig's full resolution: W × H × 1 ("haemoglobin"). Weight inputs not in
// `weights` are 0. Throws Error(kInvalidArgument) for a malformed graph (an operand not earlier, an
// unknown texture) naming the op.
image::Map interpret_graph(const RigGraph& graph, const Rig& rig, const Weights& weights, int nthreads = 0);

}  // namespace perfuse::rig
