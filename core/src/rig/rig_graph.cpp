#include "perfuse/rig/rig_graph.h"

#include <fmt/format.h>

#include "perfuse/base/error.h"
#include "perfuse/image/map_algo.h"

namespace perfuse::rig {

const char* graph_op_kind_name(GraphOpKind kind) {
  switch (kind) {
    case GraphOpKind::kTextureFetch:
      return "texture_fetch";
    case GraphOpKind::kWeightInput:
      return "weight_input";
    case GraphOpKind::kConstant:
      return "constant";
    case GraphOpKind::kMultiply:
      return "multiply";
    case GraphOpKind::kAdd:
      return "add";
  }
  return "unknown";
}

RigGraph rig_graph(const Rig& rig) {
  RigGraph graph;
  auto push = [&](GraphOp op) {
    graph.ops.push_back(std::move(op));
    return static_cast<int>(graph.ops.size()) - 1;
  };
  auto fetch = [&](const std::string& texture, const RigFile& file) {
    GraphOp op;
    op.kind = GraphOpKind::kTextureFetch;
    op.texture = texture;
    op.file = file;
    return push(op);
  };
  auto binary = [&](GraphOpKind kind, int a, int b) {
    GraphOp op;
    op.kind = kind;
    op.a = a;
    op.b = b;
    return push(op);
  };
  auto weight = [&](const std::string& name) {
    GraphOp op;
    op.kind = GraphOpKind::kWeightInput;
    op.weight = name;
    return push(op);
  };
  auto constant = [&](double value) {
    GraphOp op;
    op.kind = GraphOpKind::kConstant;
    op.value = value;
    return push(op);
  };
  // Neutral term: w0 · bias0 and w0 · 1.
  const int w0 = weight("neutral");
  int bias = binary(GraphOpKind::kMultiply, w0, fetch("neutral_bias", rig.neutral_bias_file));
  int scale = w0;
  for (const RigExpression& e : rig.expressions) {
    const int w = binary(GraphOpKind::kMultiply, weight(e.name), constant(e.gain));  // wi · gi
    bias = binary(GraphOpKind::kAdd, bias,
                  binary(GraphOpKind::kMultiply, w, fetch(e.name + ".bias", e.bias_file)));
    scale = binary(GraphOpKind::kAdd, scale,
                   binary(GraphOpKind::kMultiply, w, fetch(e.name + ".scale", e.scale_file)));
  }
  // H = B + H0 · S (Eq 4.15).
  graph.output =
      binary(GraphOpKind::kAdd, bias, binary(GraphOpKind::kMultiply, fetch("h0", rig.h0_file), scale));
  return graph;
}

image::Map interpret_graph(const RigGraph& graph, const Rig& rig, const Weights& weights, int nthreads) {
  // Each value is a full-resolution map, or a scalar (weights, constants and their products).
  struct Value {
    bool is_map = false;
    double scalar = 0;
    image::Map map;
  };
  std::vector<Value> values(graph.ops.size());
  const std::size_t pixels = std::size_t(rig.width) * rig.height;
  auto texture = [&](const std::string& name) -> const image::Map& {
    if (name == "h0") return rig.h0;
    if (name == "neutral_bias") return rig.neutral_bias;
    const auto dot = name.rfind('.');
    const int index = dot == std::string::npos ? -1 : rig.find_expression(name.substr(0, dot));
    if (index >= 0 && name.substr(dot) == ".bias") return rig.expressions[index].bias;
    if (index >= 0 && name.substr(dot) == ".scale") return rig.expressions[index].scale;
    throw Error(ErrorCode::kInvalidArgument, fmt::format("graph: unknown texture \"{}\"", name));
  };
  for (std::size_t i = 0; i < graph.ops.size(); ++i) {
    const GraphOp& op = graph.ops[i];
    Value& v = values[i];
    switch (op.kind) {
      case GraphOpKind::kTextureFetch: {
        const image::Map& t = texture(op.texture);
        v.is_map = true;
        v.map = image::resample_bilinear(t, rig.width, rig.height, nthreads);  // the host's linear fetch
        break;
      }
      case GraphOpKind::kWeightInput: {
        if (op.weight == "neutral") {
          v.scalar = weights.neutral;
        } else {
          const auto it = weights.expressions.find(op.weight);
          v.scalar = it == weights.expressions.end() ? 0.0 : it->second;
        }
        break;
      }
      case GraphOpKind::kConstant:
        v.scalar = op.value;
        break;
      case GraphOpKind::kMultiply:
      case GraphOpKind::kAdd: {
        if (op.a < 0 || op.b < 0 || op.a >= int(i) || op.b >= int(i)) {
          throw Error(ErrorCode::kInvalidArgument,
                      fmt::format("graph: op {} uses an operand not before it", i));
        }
        const Value& a = values[op.a];
        const Value& b = values[op.b];
        const bool multiply = op.kind == GraphOpKind::kMultiply;
        if (!a.is_map && !b.is_map) {
          v.scalar = multiply ? a.scalar * b.scalar : a.scalar + b.scalar;
          break;
        }
        v.is_map = true;
        v.map = image::Map(rig.width, rig.height, {"haemoglobin"});
        for (std::size_t p = 0; p < pixels; ++p) {
          const double x = a.is_map ? a.map.data()[p] : a.scalar;
          const double y = b.is_map ? b.map.data()[p] : b.scalar;
          v.map.data()[p] = static_cast<float>(multiply ? x * y : x + y);
        }
        break;
      }
    }
  }
  if (graph.output < 0 || graph.output >= int(values.size()) || !values[graph.output].is_map) {
    throw Error(ErrorCode::kInvalidArgument, "graph: the output op is missing or not a map");
  }
  image::Map out = std::move(values[graph.output].map);
  out.set_channel_name(0, "haemoglobin");
  return out;
}

}  // namespace perfuse::rig
