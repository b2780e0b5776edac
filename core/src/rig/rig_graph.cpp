#include "perfuse/rig/rig_graph.h"

#include <algorithm>
#include <cmath>

#include <fmt/format.h>

#include "perfuse/base/error.h"
#include "perfuse/base/parallel.h"
#include "perfuse/image/map_algo.h"

namespace perfuse::rig {

namespace {

struct KindName {
  GraphOpKind kind;
  const char* name;
};
constexpr KindName kKindNames[] = {
    {GraphOpKind::kTextureFetch, "texture_fetch"},
    {GraphOpKind::kTextureFetch2D, "texture_fetch_2d"},
    {GraphOpKind::kWeightInput, "weight_input"},
    {GraphOpKind::kStateInput, "state_input"},
    {GraphOpKind::kAttributeInput, "attribute_input"},
    {GraphOpKind::kConstant, "constant"},
    {GraphOpKind::kAdd, "add"},
    {GraphOpKind::kMultiply, "multiply"},
    {GraphOpKind::kDivide, "divide"},
    {GraphOpKind::kMaximum, "maximum"},
    {GraphOpKind::kMinimum, "minimum"},
    {GraphOpKind::kLog, "log"},
};

bool is_binary(GraphOpKind kind) {
  return kind == GraphOpKind::kAdd || kind == GraphOpKind::kMultiply || kind == GraphOpKind::kDivide ||
         kind == GraphOpKind::kMaximum || kind == GraphOpKind::kMinimum;
}

double apply(GraphOpKind kind, double x, double y) {
  switch (kind) {
    case GraphOpKind::kAdd:
      return x + y;
    case GraphOpKind::kMultiply:
      return x * y;
    case GraphOpKind::kDivide:
      return x / y;
    case GraphOpKind::kMaximum:
      return std::max(x, y);
    case GraphOpKind::kMinimum:
      return std::min(x, y);
    case GraphOpKind::kLog:
      return std::log(x);
    default:
      return 0;
  }
}

// Bilinear fetch of a multi-channel texture at continuous pixel coordinates, edges clamped.
void fetch_bilinear(const image::Map& t, double px, double py, float* out) {
  const int W = t.width(), H = t.height();
  px = std::clamp(px, 0.0, double(W - 1));
  py = std::clamp(py, 0.0, double(H - 1));
  const int x0 = std::min(int(px), W - 1), y0 = std::min(int(py), H - 1);
  const int x1 = std::min(x0 + 1, W - 1), y1 = std::min(y0 + 1, H - 1);
  const double fx = px - x0, fy = py - y0;
  for (int c = 0; c < t.channels(); ++c) {
    const float* p = t.plane(c);
    const double top = p[std::size_t(y0) * W + x0] * (1 - fx) + p[std::size_t(y0) * W + x1] * fx;
    const double bottom = p[std::size_t(y1) * W + x0] * (1 - fx) + p[std::size_t(y1) * W + x1] * fx;
    out[c] = static_cast<float>(top * (1 - fy) + bottom * fy);
  }
}

}  // namespace

const char* graph_op_kind_name(GraphOpKind kind) {
  for (const KindName& k : kKindNames)
    if (k.kind == kind) return k.name;
  return "unknown";
}

GraphOpKind parse_graph_op_kind(const std::string& name) {
  for (const KindName& k : kKindNames)
    if (name == k.name) return k.kind;
  throw Error(ErrorCode::kInvalidArgument, fmt::format("graph: unknown op \"{}\"", name));
}

double RigLutAxis::coordinate(double v) const {
  const double f = [&](double x) { return log ? std::log(x) : x; }(std::max(v, first));
  const double f0 = log ? std::log(first) : first, f1 = log ? std::log(last) : last;
  const double t = std::clamp((f - f0) / (f1 - f0), 0.0, 1.0);
  return (t * (count - 1) + 0.5) / count;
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
  auto unary = [&](GraphOpKind kind, int a) {
    GraphOp op;
    op.kind = kind;
    op.a = a;
    return push(op);
  };
  std::map<double, int> constants;
  auto constant = [&](double value) {
    const auto it = constants.find(value);
    if (it != constants.end()) return it->second;
    GraphOp op;
    op.kind = GraphOpKind::kConstant;
    op.value = value;
    return constants[value] = push(op);
  };
  const auto add = [&](int a, int b) { return binary(GraphOpKind::kAdd, a, b); };
  const auto mul = [&](int a, int b) { return binary(GraphOpKind::kMultiply, a, b); };

  // Every op is pushed in its own statement, so the op order is the same whatever the compiler's order
  // of evaluating arguments (it is the order GCC's right-to-left evaluation gave before, which existing
  // rig.json files and perfuse._numpy.rig_graph hold).

  // Eq 5.1 in the graph: c_i = max(0, r_i), s = Σ c_i, d = max(1, s), neutral share max(0, 1 − s).
  std::vector<int> clamped;
  int sum = -1;
  for (const RigExpression& e : rig.expressions) {
    const int zero = constant(0);
    GraphOp w;
    w.kind = GraphOpKind::kWeightInput;
    w.weight = e.name;
    const int raw = push(w);
    const int c = binary(GraphOpKind::kMaximum, raw, zero);
    clamped.push_back(c);
    sum = sum < 0 ? c : add(sum, c);
  }
  const int one = constant(1);
  const bool additive = rig.blending == Blending::kAdditive;
  // Additive blending (rig.h "Blending"): d = 1, the neutral's share 1 − s, H clamped at 0.
  const int denominator = additive ? -1 : binary(GraphOpKind::kMaximum, sum, one);
  const int minus_one = constant(-1);
  const int minus_sum = mul(sum, minus_one);
  const int rest = add(one, minus_sum);
  const int neutral_share = additive ? rest : binary(GraphOpKind::kMaximum, rest, constant(0));
  const int neutral_bias = fetch("neutral_bias", rig.neutral_bias_file);
  int bias = mul(neutral_share, neutral_bias);
  int scale = neutral_share;
  for (std::size_t i = 0; i < rig.expressions.size(); ++i) {
    const RigExpression& e = rig.expressions[i];
    const int w = mul(clamped[i], constant(e.gain));  // c_i · g_i
    const int bias_i = fetch(e.name + ".bias", e.bias_file);
    const int weighted_bias = mul(w, bias_i);
    bias = add(bias, weighted_bias);
    const int scale_i = fetch(e.name + ".scale", e.scale_file);
    const int weighted_scale = mul(w, scale_i);
    scale = add(scale, weighted_scale);
  }
  // H = (B + H0 · S) / d (Eq 4.15).
  const int h0 = fetch("h0", rig.h0_file);
  const int h0_scale = mul(h0, scale);
  const int numerator = add(bias, h0_scale);
  int haemoglobin = additive ? binary(GraphOpKind::kMaximum, numerator, constant(0))
                             : binary(GraphOpKind::kDivide, numerator, denominator);
  // States: F = max(0, 1 + Σ c_s (G_s − 1)), c_s = min(1, max(0, r_s)); H' = H · F. A rig without
  // states has none of these ops (its graph is the one it always had).
  int state_factor = -1;
  if (!rig.states.empty()) {
    int factor = one;
    for (const RigState& state : rig.states) {
      GraphOp r;
      r.kind = GraphOpKind::kStateInput;
      r.state = state.name;
      const int raw = push(r);
      const int at_least_zero = binary(GraphOpKind::kMaximum, raw, constant(0));
      const int c = binary(GraphOpKind::kMinimum, at_least_zero, one);
      const int gain = fetch(state.name + ".gain", state.gain_file);
      const int change = add(gain, minus_one);
      const int term = mul(c, change);
      factor = add(factor, term);
    }
    state_factor = binary(GraphOpKind::kMaximum, factor, constant(0));
    haemoglobin = mul(haemoglobin, state_factor);
  }
  graph.outputs["haemoglobin"] = haemoglobin;
  graph.output = haemoglobin;
  const int melanin = fetch("neutral_melanin", rig.neutral_melanin_file);
  graph.outputs["melanin"] = melanin;

  // The LUT coordinate of a value: clamp to the axis, map through ln (log axes), centre on texels.
  auto axis_coordinate = [&](int x, const RigLutAxis& axis, bool flip) {
    int f = binary(GraphOpKind::kMaximum, x, constant(axis.first));
    if (axis.log) f = unary(GraphOpKind::kLog, f);
    const double f0 = axis.log ? std::log(axis.first) : axis.first;
    const double f1 = axis.log ? std::log(axis.last) : axis.last;
    const double k = 1.0 / (f1 - f0);
    const int offset = constant(-f0 * k);
    const int scaled = mul(f, constant(k));
    const int shifted = add(scaled, offset);
    const int t = binary(GraphOpKind::kMinimum, shifted, one);
    double a = double(axis.count - 1) / axis.count, b = 0.5 / axis.count;
    if (flip) {  // v = 1 − (y + 0.5) / H
      a = -a;
      b = 1.0 - b;
    }
    const int intercept = constant(b);
    const int sloped = mul(t, constant(a));
    return add(sloped, intercept);
  };
  auto albedo = [&](int h) {
    GraphOp op;
    op.kind = GraphOpKind::kTextureFetch2D;
    op.texture = "albedo_lut";
    op.file = {rig.albedo_lut->file, "R,G,B"};
    op.a = axis_coordinate(melanin, rig.albedo_lut->melanin, false);
    op.b = axis_coordinate(h, rig.albedo_lut->haemoglobin, true);
    return push(op);
  };
  if (rig.albedo_lut) graph.outputs["albedo"] = albedo(haemoglobin);
  if (rig.beta) {
    GraphOp attribute;
    attribute.kind = GraphOpKind::kAttributeInput;
    attribute.attribute = kDivergenceAttribute;
    const int divergence = push(attribute);
    const int beta = fetch("beta", rig.beta_file);
    const int beta_term = mul(beta, divergence);
    const int neutral = fetch("neutral_haemoglobin", rig.neutral_haemoglobin_file);
    int geometric = add(neutral, beta_term);
    if (state_factor >= 0) geometric = mul(geometric, state_factor);
    graph.outputs["geometric_haemoglobin"] = geometric;
    if (rig.albedo_lut) graph.outputs["geometric_albedo"] = albedo(geometric);
  }
  return graph;
}

image::Map interpret_graph(const RigGraph& graph, const Rig& rig,
                           const std::map<std::string, double>& raw_weights, const std::string& output,
                           const std::map<std::string, image::Map>& attributes, int nthreads) {
  const auto found = graph.outputs.find(output);
  if (found == graph.outputs.end()) {
    std::string names;
    for (const auto& [name, index] : graph.outputs)
      names += (names.empty() ? "" : ", ") + name;
    throw Error(ErrorCode::kInvalidArgument,
                fmt::format("graph: no output \"{}\" (this rig has: {})", output, names));
  }
  const int n = static_cast<int>(graph.ops.size());
  const int root = found->second;
  if (root < 0 || root >= n) throw Error(ErrorCode::kInvalidArgument, "graph: the output op is missing");
  // Only the ops the output depends on.
  std::vector<char> needed(n, 0);
  needed[root] = 1;
  for (int i = root; i >= 0; --i) {
    if (!needed[i]) continue;
    const GraphOp& op = graph.ops[i];
    for (const int operand : {op.a, op.b}) {
      const bool uses = is_binary(op.kind) || op.kind == GraphOpKind::kTextureFetch2D ||
                        (op.kind == GraphOpKind::kLog && operand == op.a);
      if (!uses) continue;
      if (operand < 0 || operand >= i) {
        throw Error(ErrorCode::kInvalidArgument,
                    fmt::format("graph: op {} uses an operand not before it", i));
      }
      needed[operand] = 1;
    }
  }
  // Each value is a full-resolution map (one channel; three for a 2-D fetch), or a scalar.
  struct Value {
    bool is_map = false;
    double scalar = 0;
    image::Map map;
  };
  std::vector<Value> values(n);
  const int W = rig.width, H = rig.height;
  const std::size_t pixels = std::size_t(W) * H;
  auto texture = [&](const std::string& name) -> const image::Map& {
    if (name == "h0") return rig.h0;
    if (name == "neutral_bias") return rig.neutral_bias;
    if (name == "neutral_haemoglobin") return rig.neutral_haemoglobin;
    if (name == "neutral_melanin") return rig.neutral_melanin;
    if (name == "beta" && rig.beta) return *rig.beta;
    if (name == "albedo_lut" && rig.albedo_lut) return rig.albedo_lut->lut;
    const auto dot = name.rfind('.');
    const int index = dot == std::string::npos ? -1 : rig.find_expression(name.substr(0, dot));
    if (index >= 0 && name.substr(dot) == ".bias") return rig.expressions[index].bias;
    if (index >= 0 && name.substr(dot) == ".scale") return rig.expressions[index].scale;
    const int state = dot == std::string::npos ? -1 : rig.find_state(name.substr(0, dot));
    if (state >= 0 && name.substr(dot) == ".gain") return rig.states[state].gain;
    throw Error(ErrorCode::kInvalidArgument, fmt::format("graph: unknown texture \"{}\"", name));
  };
  for (int i = 0; i < n; ++i) {
    if (!needed[i]) continue;
    const GraphOp& op = graph.ops[i];
    Value& v = values[i];
    switch (op.kind) {
      case GraphOpKind::kTextureFetch:
        v.is_map = true;
        v.map = image::resample_bilinear(texture(op.texture), W, H, nthreads);  // the host's linear fetch
        break;
      case GraphOpKind::kTextureFetch2D: {
        const image::Map& t = texture(op.texture);
        const Value& u = values[op.a];
        const Value& w = values[op.b];
        v.is_map = true;
        v.map = image::Map(W, H, {"R", "G", "B"});
        parallel_chunks(H, 8, nthreads, [&](int y0, int y1) {
          float rgb[3];
          for (int y = y0; y < y1; ++y)
            for (int x = 0; x < W; ++x) {
              const std::size_t p = std::size_t(y) * W + x;
              const double uu = u.is_map ? u.map.data()[p] : u.scalar;
              const double vv = w.is_map ? w.map.data()[p] : w.scalar;
              fetch_bilinear(t, uu * t.width() - 0.5, (1.0 - vv) * t.height() - 0.5, rgb);
              for (int c = 0; c < 3; ++c)
                v.map.plane(c)[p] = rgb[c];
            }
        });
        break;
      }
      case GraphOpKind::kWeightInput: {
        const auto it = raw_weights.find(op.weight);
        v.scalar = it == raw_weights.end() ? 0.0 : it->second;
        break;
      }
      case GraphOpKind::kStateInput: {
        const auto it = raw_weights.find(op.state);
        v.scalar = it == raw_weights.end() ? 0.0 : it->second;
        break;
      }
      case GraphOpKind::kAttributeInput: {
        const auto it = attributes.find(op.attribute);
        if (it == attributes.end()) {
          throw Error(ErrorCode::kInvalidArgument,
                      fmt::format("graph: op {} needs the attribute \"{}\" (a {} x {} map), none given", i,
                                  op.attribute, W, H));
        }
        if (it->second.width() != W || it->second.height() != H || it->second.channels() != 1) {
          throw Error(
              ErrorCode::kInvalidArgument,
              fmt::format("graph: attribute \"{}\" is {} x {} x {}, expected {} x {} x 1", op.attribute,
                          it->second.width(), it->second.height(), it->second.channels(), W, H));
        }
        v.is_map = true;
        v.map = it->second;
        break;
      }
      case GraphOpKind::kConstant:
        v.scalar = op.value;
        break;
      default: {  // arithmetic
        const Value& a = values[op.a];
        const Value& b = op.kind == GraphOpKind::kLog ? a : values[op.b];
        if (!a.is_map && !b.is_map) {
          v.scalar = apply(op.kind, a.scalar, b.scalar);
          break;
        }
        v.is_map = true;
        v.map = image::Map(W, H, {"value"});
        float* out = v.map.data();
        for (std::size_t p = 0; p < pixels; ++p) {
          const double x = a.is_map ? a.map.data()[p] : a.scalar;
          const double y = b.is_map ? b.map.data()[p] : b.scalar;
          out[p] = static_cast<float>(apply(op.kind, x, y));
        }
      }
    }
  }
  if (!values[root].is_map) throw Error(ErrorCode::kInvalidArgument, "graph: the output op is not a map");
  image::Map out = std::move(values[root].map);
  if (out.channels() == 1) out.set_channel_name(0, output);
  return out;
}

}  // namespace perfuse::rig
