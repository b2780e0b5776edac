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

namespace {

// Pushes ops in order; constants are shared. Every op is pushed in its own statement, so the op order is
// the same whatever the compiler's order of evaluating arguments (it is the order GCC's right-to-left
// evaluation gave before, which existing rig.json files and perfuse._numpy.rig_graph hold).
class GraphBuilder {
 public:
  explicit GraphBuilder(const Rig& rig) : rig_(rig) {}

  RigGraph build() {
    const int haemoglobin = with_states(expressions_haemoglobin());
    graph_.outputs["haemoglobin"] = haemoglobin;
    graph_.output = haemoglobin;
    const int melanin = fetch("neutral_melanin", rig_.neutral_melanin_file);
    graph_.outputs["melanin"] = melanin;
    if (rig_.albedo_lut) graph_.outputs["albedo"] = albedo(melanin, haemoglobin);
    if (rig_.beta) geometric_outputs(melanin);
    return std::move(graph_);
  }

 private:
  int push(GraphOp op) {
    graph_.ops.push_back(std::move(op));
    return static_cast<int>(graph_.ops.size()) - 1;
  }
  int fetch(const std::string& texture, const RigFile& file) {
    GraphOp op;
    op.kind = GraphOpKind::kTextureFetch;
    op.texture = texture;
    op.file = file;
    return push(op);
  }
  int binary(GraphOpKind kind, int a, int b) {
    GraphOp op;
    op.kind = kind;
    op.a = a;
    op.b = b;
    return push(op);
  }
  int unary(GraphOpKind kind, int a) {
    GraphOp op;
    op.kind = kind;
    op.a = a;
    return push(op);
  }
  int constant(double value) {
    const auto it = constants_.find(value);
    if (it != constants_.end()) return it->second;
    GraphOp op;
    op.kind = GraphOpKind::kConstant;
    op.value = value;
    return constants_[value] = push(op);
  }
  int add(int a, int b) { return binary(GraphOpKind::kAdd, a, b); }
  int mul(int a, int b) { return binary(GraphOpKind::kMultiply, a, b); }

  // Eq 5.1 in the graph: c_i = max(0, r_i), s = Σ c_i, d = max(1, s), neutral share max(0, 1 − s); then
  // H = (B + H0 · S) / d (Eq 4.15). Additive blending (rig.h "Blending"): d = 1, the neutral's share
  // 1 − s, H clamped at 0.
  int expressions_haemoglobin() {
    std::vector<int> clamped;
    int sum = -1;
    for (const RigExpression& e : rig_.expressions) {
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
    const bool additive = rig_.blending == Blending::kAdditive;
    const int denominator = additive ? -1 : binary(GraphOpKind::kMaximum, sum, one);
    const int minus_one = constant(-1);
    const int minus_sum = mul(sum, minus_one);
    const int rest = add(one, minus_sum);
    const int neutral_share = additive ? rest : binary(GraphOpKind::kMaximum, rest, constant(0));
    const int neutral_bias = fetch("neutral_bias", rig_.neutral_bias_file);
    int bias = mul(neutral_share, neutral_bias);
    int scale = neutral_share;
    for (std::size_t i = 0; i < rig_.expressions.size(); ++i) {
      const RigExpression& e = rig_.expressions[i];
      const int w = mul(clamped[i], constant(e.gain));  // c_i · g_i
      const int bias_i = fetch(e.name + ".bias", e.bias_file);
      const int weighted_bias = mul(w, bias_i);
      bias = add(bias, weighted_bias);
      const int scale_i = fetch(e.name + ".scale", e.scale_file);
      const int weighted_scale = mul(w, scale_i);
      scale = add(scale, weighted_scale);
    }
    const int h0 = fetch("h0", rig_.h0_file);
    const int h0_scale = mul(h0, scale);
    const int numerator = add(bias, h0_scale);
    return additive ? binary(GraphOpKind::kMaximum, numerator, constant(0))
                    : binary(GraphOpKind::kDivide, numerator, denominator);
  }

  // States: F = max(0, 1 + Σ c_s (G_s − 1)), c_s = min(1, max(0, r_s)); H' = H · F. A rig without
  // states has none of these ops (its graph is the one it always had).
  int with_states(int haemoglobin) {
    if (rig_.states.empty()) return haemoglobin;
    const int one = constant(1), minus_one = constant(-1);
    int factor = one;
    for (const RigState& state : rig_.states) {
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
    state_factor_ = binary(GraphOpKind::kMaximum, factor, constant(0));
    return mul(haemoglobin, state_factor_);
  }

  // The LUT coordinate of a value: clamp to the axis, map through ln (log axes), centre on texels.
  int axis_coordinate(int x, const RigLutAxis& axis, bool flip) {
    int f = binary(GraphOpKind::kMaximum, x, constant(axis.first));
    if (axis.log) f = unary(GraphOpKind::kLog, f);
    const double f0 = axis.log ? std::log(axis.first) : axis.first;
    const double f1 = axis.log ? std::log(axis.last) : axis.last;
    const double k = 1.0 / (f1 - f0);
    const int offset = constant(-f0 * k);
    const int scaled = mul(f, constant(k));
    const int shifted = add(scaled, offset);
    const int t = binary(GraphOpKind::kMinimum, shifted, constant(1));
    double a = double(axis.count - 1) / axis.count, b = 0.5 / axis.count;
    if (flip) {  // v = 1 − (y + 0.5) / H
      a = -a;
      b = 1.0 - b;
    }
    const int intercept = constant(b);
    const int sloped = mul(t, constant(a));
    return add(sloped, intercept);
  }

  int albedo(int melanin, int haemoglobin) {
    GraphOp op;
    op.kind = GraphOpKind::kTextureFetch2D;
    op.texture = "albedo_lut";
    op.file = {rig_.albedo_lut->file, "R,G,B"};
    op.a = axis_coordinate(melanin, rig_.albedo_lut->melanin, false);
    op.b = axis_coordinate(haemoglobin, rig_.albedo_lut->haemoglobin, true);
    return push(op);
  }

  // The geometric model (docs/science.md §6): (H_neutral + β · divergence) · F, and its albedo.
  void geometric_outputs(int melanin) {
    GraphOp attribute;
    attribute.kind = GraphOpKind::kAttributeInput;
    attribute.attribute = kDivergenceAttribute;
    const int divergence = push(attribute);
    const int beta = fetch("beta", rig_.beta_file);
    const int beta_term = mul(beta, divergence);
    const int neutral = fetch("neutral_haemoglobin", rig_.neutral_haemoglobin_file);
    int geometric = add(neutral, beta_term);
    if (state_factor_ >= 0) geometric = mul(geometric, state_factor_);
    graph_.outputs["geometric_haemoglobin"] = geometric;
    if (rig_.albedo_lut) graph_.outputs["geometric_albedo"] = albedo(melanin, geometric);
  }

  const Rig& rig_;
  RigGraph graph_;
  std::map<double, int> constants_;
  int state_factor_ = -1;
};

}  // namespace

RigGraph rig_graph(const Rig& rig) {
  return GraphBuilder(rig).build();
}

namespace {

// The op an output names; Error naming the outputs the rig has when it has no such output.
int output_root(const RigGraph& graph, const std::string& output) {
  const auto found = graph.outputs.find(output);
  if (found == graph.outputs.end()) {
    std::string names;
    for (const auto& [name, index] : graph.outputs)
      names += (names.empty() ? "" : ", ") + name;
    throw Error(ErrorCode::kInvalidArgument,
                fmt::format("graph: no output \"{}\" (this rig has: {})", output, names));
  }
  const int root = found->second;
  if (root < 0 || root >= static_cast<int>(graph.ops.size()))
    throw Error(ErrorCode::kInvalidArgument, "graph: the output op is missing");
  return root;
}

// Only the ops `root` depends on; every operand must come before its op.
std::vector<char> needed_ops(const RigGraph& graph, int root) {
  std::vector<char> needed(graph.ops.size(), 0);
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
  return needed;
}

// The rig's map a texture op names.
const image::Map& rig_texture(const Rig& rig, const std::string& name) {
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
}

// Each value is a full-resolution map (one channel; three for a 2-D fetch), or a scalar.
struct Value {
  bool is_map = false;
  double scalar = 0;
  image::Map map;
  double at(std::size_t p) const { return is_map ? map.data()[p] : scalar; }
};

// A 2-D fetch of `t` at the texture coordinates (u, v) per texel (v up, as hosts sample).
image::Map fetch_2d(const image::Map& t, const Value& u, const Value& v, int W, int H, int nthreads) {
  image::Map out(W, H, {"R", "G", "B"});
  parallel_chunks(H, 8, nthreads, [&](int y0, int y1) {
    float rgb[3];
    for (int y = y0; y < y1; ++y)
      for (int x = 0; x < W; ++x) {
        const std::size_t p = std::size_t(y) * W + x;
        fetch_bilinear(t, u.at(p) * t.width() - 0.5, (1.0 - v.at(p)) * t.height() - 0.5, rgb);
        for (int c = 0; c < 3; ++c)
          out.plane(c)[p] = rgb[c];
      }
  });
  return out;
}

// An attribute input: the host's per-texel map, checked against the rig's size.
const image::Map& attribute_map(const std::map<std::string, image::Map>& attributes, const GraphOp& op, int i,
                                int W, int H) {
  const auto it = attributes.find(op.attribute);
  if (it == attributes.end()) {
    throw Error(ErrorCode::kInvalidArgument,
                fmt::format("graph: op {} needs the attribute \"{}\" (a {} x {} map), none given", i,
                            op.attribute, W, H));
  }
  if (it->second.width() != W || it->second.height() != H || it->second.channels() != 1) {
    throw Error(ErrorCode::kInvalidArgument,
                fmt::format("graph: attribute \"{}\" is {} x {} x {}, expected {} x {} x 1", op.attribute,
                            it->second.width(), it->second.height(), it->second.channels(), W, H));
  }
  return it->second;
}

// An arithmetic op on two values (log: on a alone): a scalar when both are, else a map.
Value arithmetic(GraphOpKind kind, const Value& a, const Value& b, int W, int H) {
  Value v;
  if (!a.is_map && !b.is_map) {
    v.scalar = apply(kind, a.scalar, b.scalar);
    return v;
  }
  v.is_map = true;
  v.map = image::Map(W, H, {"value"});
  float* out = v.map.data();
  const std::size_t pixels = std::size_t(W) * H;
  for (std::size_t p = 0; p < pixels; ++p)
    out[p] = static_cast<float>(apply(kind, a.at(p), b.at(p)));
  return v;
}

double named_input(const std::map<std::string, double>& raw, const std::string& name) {
  const auto it = raw.find(name);
  return it == raw.end() ? 0.0 : it->second;
}

}  // namespace

image::Map interpret_graph(const RigGraph& graph, const Rig& rig,
                           const std::map<std::string, double>& raw_weights, const std::string& output,
                           const std::map<std::string, image::Map>& attributes, int nthreads) {
  const int root = output_root(graph, output);
  const std::vector<char> needed = needed_ops(graph, root);
  std::vector<Value> values(graph.ops.size());
  const int W = rig.width, H = rig.height;
  for (int i = 0; i <= root; ++i) {
    if (!needed[i]) continue;
    const GraphOp& op = graph.ops[i];
    Value& v = values[i];
    switch (op.kind) {
      case GraphOpKind::kTextureFetch:
        v.is_map = true;
        v.map = image::resample_bilinear(rig_texture(rig, op.texture), W, H,
                                         nthreads);  // the host's linear fetch
        break;
      case GraphOpKind::kTextureFetch2D:
        v.is_map = true;
        v.map = fetch_2d(rig_texture(rig, op.texture), values[op.a], values[op.b], W, H, nthreads);
        break;
      case GraphOpKind::kWeightInput:
        v.scalar = named_input(raw_weights, op.weight);
        break;
      case GraphOpKind::kStateInput:
        v.scalar = named_input(raw_weights, op.state);
        break;
      case GraphOpKind::kAttributeInput:
        v.is_map = true;
        v.map = attribute_map(attributes, op, i, W, H);
        break;
      case GraphOpKind::kConstant:
        v.scalar = op.value;
        break;
      default:  // arithmetic
        v = arithmetic(op.kind, values[op.a], op.kind == GraphOpKind::kLog ? values[op.a] : values[op.b], W,
                       H);
    }
  }
  if (!values[root].is_map) throw Error(ErrorCode::kInvalidArgument, "graph: the output op is not a map");
  image::Map out = std::move(values[root].map);
  if (out.channels() == 1) out.set_channel_name(0, output);
  return out;
}

}  // namespace perfuse::rig
