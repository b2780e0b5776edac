// perfuse/rig/rig_graph.h — the rig as an op list that hosts turn into shading nodes (DESIGN "Hosts"), and
// a CPU interpreter of it, the reference the hosts' graphs are compared with.
//
// Outputs (named; a host builds the ones it shows):
//   haemoglobin             H = (B + H0 · S) / d  (Eq 4.15 with the weights of Eq 5.1 folded in):
//                           c_i = max(0, r_i) for the raw blend-shape weights r_i (weight inputs),
//                           s = Σ c_i, d = max(1, s), B = max(0, 1 − s) · bias0 + Σ c_i g_i bias_i,
//                           S = max(0, 1 − s) + Σ c_i g_i scale_i — so hosts connect shape-key values
//                           directly and the normalisation happens in the graph;
//                           With states (rig.h "States"), H is then multiplied by the state factor
//                           F = max(0, 1 + Σs c_s (Gs − 1)), c_s = min(1, max(0, r_s)) for the raw
//                           state intensities r_s (state inputs) and Gs the state's gain texture;
//   melanin                 the neutral melanin map;
//   albedo                  the albedo LUT (x = melanin, y = haemoglobin) at the LUT coordinates of
//                           (melanin, haemoglobin), when the rig has a LUT;
//   geometric_haemoglobin   (H_neutral + β · div) · F (docs/science.md §6), div a per-vertex attribute
//                           ("perfuse_divergence"), when the rig has β; geometric_albedo likewise.
//
// Texture fetches are bilinear, pixel centres aligned, edges clamped (a host's linear filter with
// "extend"). A 2-D fetch takes texture coordinates (u, v) from two ops, in the mesh-UV convention
// (u = (x + 0.5) / W, v = 1 − (y + 0.5) / H). Ops refer to earlier ops by index, so the list is already
// in evaluation order.
#pragma once

#include <map>
#include <string>
#include <vector>

#include "perfuse/image/map.h"
#include "perfuse/rig/rig.h"

namespace perfuse::rig {

enum class GraphOpKind {
  kTextureFetch,    // scalar: texture `texture`, file.file / file.channel, at the mesh UV
  kTextureFetch2D,  // colour: texture `texture` (channels R, G, B of file.file) at (a, b) = (u, v)
  kWeightInput,     // scalar: the raw blend-shape weight of expression `weight`
  kStateInput,      // scalar: the raw intensity of state `state` (hosts: 0 … 1, e.g. a custom property)
  kAttributeInput,  // scalar: per-vertex attribute `attribute`, interpolated
  kConstant,        // scalar `value`
  kAdd,
  kMultiply,
  kDivide,
  kMaximum,
  kMinimum,  // binary: a op b
  kLog,      // unary: natural logarithm of a
};
const char* graph_op_kind_name(GraphOpKind kind);  // "texture_fetch", "texture_fetch_2d", "weight_input", …
GraphOpKind parse_graph_op_kind(const std::string& name);  // throws Error(kInvalidArgument) naming it

struct GraphOp {
  GraphOpKind kind = GraphOpKind::kConstant;
  // Texture fetches: "h0", "neutral_bias", "neutral_haemoglobin", "neutral_melanin", "beta",
  // "albedo_lut", "<expression>.bias", "<expression>.scale", "<state>.gain".
  std::string texture;
  RigFile file;           // texture fetch: file and channel (2-D fetch: channel "R,G,B")
  std::string weight;     // weight input: an expression name
  std::string state;      // state input: a state name
  std::string attribute;  // attribute input: "perfuse_divergence"
  double value = 0;       // constant
  int a = -1, b = -1;     // operands (op indices < this op's index)
};

constexpr const char* kDivergenceAttribute = "perfuse_divergence";

struct RigGraph {
  std::vector<GraphOp> ops;
  std::map<std::string, int> outputs;  // "haemoglobin", "melanin", "albedo", "geometric_haemoglobin", …
  int output = -1;                     // outputs["haemoglobin"], for readers of the first graph layout
};

RigGraph rig_graph(const Rig& rig);

// Evaluates output `output` of `graph` at the rig's full resolution: W × H × 1 (named after the output)
// or W × H × 3 (R, G, B: the albedo outputs). `raw_weights` are the graph's raw inputs by name: blend-shape
// weights of expressions and intensities of states (names are unique across both; missing: 0). `attributes`
// holds a W × H × 1 texel map per attribute input the output needs (e.g. the per-vertex divergence baked to
// texels). Only the ops the output depends on are evaluated. Throws Error(kInvalidArgument) for a malformed
// graph (an operand not earlier, an unknown texture or output, a missing attribute) naming the op.
image::Map interpret_graph(const RigGraph& graph, const Rig& rig,
                           const std::map<std::string, double>& raw_weights,
                           const std::string& output = "haemoglobin",
                           const std::map<std::string, image::Map>& attributes = {}, int nthreads = 0);

}  // namespace perfuse::rig
