"""The rig's host graph, built by the numpy backend as core/src/rig/rig_graph.cpp builds it (the same ops
in the same order with the same constants), in the JSON form rig.json and perfuse_rig_json carry:
{"ops": [...], "outputs": {name: index}, "output": index}. Evaluating it is perfuse.host.interpret_graph's.

The op order: rig_graph.cpp pushes every op in its own statement, in the order GCC's right-to-left
evaluation of arguments once gave (marked "right first" here), so every compiler lists the same ops.
"""

import math


def rig_graph(rig):
    """The graph of `rig` (a perfuse._numpy.rig_folder.RigData); see perfuse/rig/rig_graph.h."""
    ops, constants = [], {}

    def push(op):
        ops.append(op)
        return len(ops) - 1

    def fetch(texture, rig_file):
        return push({"op": "texture_fetch", "texture": texture, "file": rig_file.file, "channel": rig_file.channel})

    def binary(kind, a, b):
        return push({"op": kind, "a": a, "b": b})

    def constant(value):
        value = float(value)
        if value not in constants:
            constants[value] = push({"op": "constant", "value": value})
        return constants[value]

    def add(a, b):
        return binary("add", a, b)

    def multiply(a, b):
        return binary("multiply", a, b)

    # Eq 5.1 in the graph: c_i = max(0, r_i), s = Σ c_i, d = max(1, s), neutral share max(0, 1 − s).
    clamped, total = [], -1
    for expression in rig.expressions:
        zero = constant(0)  # right first
        c = binary("maximum", push({"op": "weight_input", "weight": expression.name}), zero)
        clamped.append(c)
        total = c if total < 0 else add(total, c)
    one = constant(1)
    additive = rig.blending == "additive"  # d = 1, the neutral's share 1 − s, H clamped at 0
    denominator = None if additive else binary("maximum", total, one)
    rest = add(one, multiply(total, constant(-1)))
    neutral_share = rest if additive else binary("maximum", rest, constant(0))
    bias = multiply(neutral_share, fetch("neutral_bias", rig.neutral_bias_file))
    scale = neutral_share
    for c, expression in zip(clamped, rig.expressions):
        weight = multiply(c, constant(expression.gain))  # c_i · g_i
        bias = add(bias, multiply(weight, fetch(expression.name + ".bias", expression.bias_file)))
        scale = add(scale, multiply(weight, fetch(expression.name + ".scale", expression.scale_file)))
    # H = (B + H0 · S) / d (Eq 4.15).
    numerator = add(bias, multiply(fetch("h0", rig.h0_file), scale))
    haemoglobin = (binary("maximum", numerator, constant(0)) if additive
                   else binary("divide", numerator, denominator))
    # States: F = max(0, 1 + Σ c_s (G_s − 1)), c_s = min(1, max(0, r_s)); H' = H · F.
    state_factor = None
    if rig.states:
        factor = one
        for state in rig.states:
            raw = push({"op": "state_input", "state": state.name})
            c = binary("minimum", binary("maximum", raw, constant(0)), one)
            change = add(fetch(state.name + ".gain", state.gain_file), constant(-1))
            factor = add(factor, multiply(c, change))
        state_factor = binary("maximum", factor, constant(0))
        haemoglobin = multiply(haemoglobin, state_factor)
    outputs = {"haemoglobin": haemoglobin}
    melanin = fetch("neutral_melanin", rig.neutral_melanin_file)
    outputs["melanin"] = melanin

    def axis_coordinate(x, axis, flip):
        """The LUT coordinate of a value: clamp to the axis, ln for log axes, centred on texels."""
        f = binary("maximum", x, constant(axis.first))
        if axis.log:
            f = push({"op": "log", "a": f})
        f0 = math.log(axis.first) if axis.log else axis.first
        f1 = math.log(axis.last) if axis.log else axis.last
        k = 1.0 / (f1 - f0)
        offset = constant(-f0 * k)  # right first
        t = binary("minimum", add(multiply(f, constant(k)), offset), one)
        slope, intercept = (axis.count - 1) / axis.count, 0.5 / axis.count
        if flip:  # v = 1 − (y + 0.5) / H
            slope, intercept = -slope, 1.0 - intercept
        intercept = constant(intercept)  # right first
        return add(multiply(t, constant(slope)), intercept)

    def albedo(h):
        lut = rig.albedo_lut
        u = axis_coordinate(melanin, lut.melanin, False)
        v = axis_coordinate(h, lut.haemoglobin, True)
        return push({"op": "texture_fetch_2d", "texture": "albedo_lut", "file": lut.file, "channels": ["R", "G", "B"],
                     "a": u, "b": v})

    if rig.albedo_lut is not None:
        outputs["albedo"] = albedo(haemoglobin)
    if rig.beta_file is not None:
        attribute = push({"op": "attribute_input", "attribute": "perfuse_divergence"})  # right first
        beta_term = multiply(fetch("beta", rig.beta_file), attribute)  # right first
        geometric = add(fetch("neutral_haemoglobin", rig.neutral_haemoglobin_file), beta_term)
        if state_factor is not None:
            geometric = multiply(geometric, state_factor)
        outputs["geometric_haemoglobin"] = geometric
        if rig.albedo_lut is not None:
            outputs["geometric_albedo"] = albedo(geometric)
    return {"ops": ops, "outputs": outputs, "output": haemoglobin}
