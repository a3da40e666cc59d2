"""C source generator of the native EME FMU: model -> ``eme_model.c`` from a template.

The template ``fmu_src/native/eme_model.c.in`` holds the numerics (manifold polynomials, the
state equation of Eq. 9, classical RK4, Newton steady state, the completion of Eq. 6, the
domain policy), written to follow :class:`eme_cosim.eme.model.EMEModel` operation by
operation. This module fills in what is specific to one model, as named C constants with
comments: sizes, the coefficients (paper names, start values, which manifold term or matrix
entry each one is), the structure tables (scheduling and free positions, exponents), scaling,
the identified domain and the FMU variable table (the same
:class:`~eme_cosim.fmu.interface.FmuInterface` as the Python EME FMU, so names, value
references, units and descriptions agree).

The hand-written FMI 2.0 layer ``fmi2_cosim.c`` and the header ``eme_model.h`` are copied
unchanged; :mod:`eme_cosim.fmu.native_build` compiles and packs everything.
"""

import logging
import math
import pathlib
import re
import textwrap

from ..data.names import shown
from ..data.stepping import SUBSTEP_SLACK
from ..errors import FMUBuildError
from ..eme import domain as eme_domain
from ..eme import newton
from ..eme import polynomial
from .vendor import FMU_SRC

LOG = logging.getLogger(__name__)

#: Folder of the C template and the hand-written FMI layer.
NATIVE_SOURCE_DIR = FMU_SRC / "native"

TEMPLATE_NAME = "eme_model.c.in"
#: Files of an FMU's ``sources/`` folder, in compile order (listed in the modelDescription).
SOURCE_FILES = ("eme_model.c", "fmi2_cosim.c")
#: Headers copied next to them (the FMI 2.0 headers come from fmpy, see native_build).
HEADER_FILES = ("eme_model.h", "fmi2_guard.h")

#: Paper tables of the preset scheduling choices (Lv et al. 2021).
PAPER_TABLES = {
    ("n_HC", "A_n"): ("Table 2", "Table 4"),
    ("W_f", "A_n"): ("Table 5", "Table 6"),
}

_PLACEHOLDER = re.compile(r"\{\{([A-Z][A-Z0-9_]*)\}\}")
#: Characters :func:`c_string` escapes although they are printable ASCII.
_STRING_UNSAFE = frozenset('"\\?')
#: Characters :func:`_comment` replaces although they are printable ASCII.
_COMMENT_UNSAFE = frozenset("\\?")
#: Between two adjacent comment delimiter characters (``*/``, ``/*``, ``//``, ``**``).
_COMMENT_PAIR = re.compile(r"(?<=[*/])(?=[*/])")
#: What a GUID may be: ``{uuid}`` of :func:`eme_cosim.fmu.model_description.guid_for` (or a
#: tag such as ``eme-batch``), short enough for the 64-byte field of a serialised FMU state.
_GUID = re.compile(r"[A-Za-z0-9{}_.-]{1,63}\Z")
_MATRIX_SOURCE = re.compile(r"^([ABCD])\[(\d+),(\d+)\]$")


def c_double(value):
    """A C double literal that reads back as exactly *value* (``repr`` round-trips)."""
    value = float(value)
    if not math.isfinite(value):
        raise FMUBuildError(f"cannot write {value!r} as a C constant; expected a finite number")
    text = repr(value)
    if "e" not in text and "." not in text and "inf" not in text:
        text += ".0"
    return text


def c_string(text):
    """A C string literal of *text* that holds nothing but its bytes.

    One of the two gates through which text of a model file reaches generated C (with
    :func:`_comment`). Printable ASCII stays as it is except ``"``, ``\\`` and ``?`` (no
    trigraph can form); every other byte of the UTF-8 encoding, control characters
    included, becomes a three-digit octal escape (octal, not hex: ``\\x`` escapes swallow
    the hex digits that follow them). Lone surrogates are written as ``\\uXXXX`` text.

    Parameters
    ----------
    text : object
        The text (``str()`` is taken).

    Returns
    -------
    str
        The literal, quotes included.
    """
    out = []
    for byte in str(text).encode("utf-8", errors="backslashreplace"):
        ch = chr(byte)
        out.append(ch if 0x20 <= byte <= 0x7E and ch not in _STRING_UNSAFE
                   else f"\\{byte:03o}")
    return '"' + "".join(out) + '"'


def _comment(text):
    """*text* made inert inside a C block comment.

    One of the two gates through which text of a model file reaches generated C (with
    :func:`c_string`). Keeps printable ASCII except ``\\`` (a backslash-newline splices
    lines, so ``*\\`` + newline + ``/`` would close the comment) and ``?`` (``??/`` is a
    backslash in C99 trigraph mode); every other character, newlines included, becomes
    ``<U+XXXX>``. A space is put between any two adjacent ``*`` / ``/``, so neither ``*/``
    (end of the comment) nor ``/*`` (``-Wcomment``) nor ``//`` remains.

    Parameters
    ----------
    text : object
        The text (``str()`` is taken).

    Returns
    -------
    str
        Text without newlines that cannot end the comment it is put in.
    """
    kept = "".join(ch if (" " <= ch <= "~" and ch not in _COMMENT_UNSAFE)
                   else f"<U+{ord(ch):04X}>" for ch in str(text))
    return _COMMENT_PAIR.sub(" ", kept)


def _note(text):
    """*text* as a one-line C block comment (through :func:`_comment`)."""
    return f"/* {_comment(text)} */"


def _item(value, label):
    """An initialiser item with a comment: ``value /* label */``."""
    return f"{value} {_note(label)}"


def _block(text, indent=""):
    """*text* as a C block comment wrapped to fit 100 columns."""
    lines = textwrap.wrap(_comment(text), width=94 - len(indent))
    if len(lines) == 1:
        return f"{indent}/* {lines[0]} */"
    body = "\n".join(f"{indent} * {line}" for line in lines[1:])
    return f"{indent}/* {lines[0]}\n{body} */"


def _coefficient_identifier(name):
    """C enumerator of a coefficient: ``k_l00`` -> ``K_l00``."""
    ident = re.sub(r"[^0-9A-Za-z_]", "_", name)
    return "K" + ident[1:] if ident.startswith("k") else "K_" + ident


def _term_text(alpha, exps):
    parts = [f"{a}^{int(e)}" for a, e in zip(alpha, exps) if e > 0]
    return " ".join(parts) if parts else "constant term"


def _array(values, fmt=str, per_line=6, indent="    "):
    items = [fmt(v) for v in values]
    lines = []
    for start in range(0, len(items), per_line):
        lines.append(indent + ", ".join(items[start:start + per_line]))
    return ",\n".join(lines)


class _Context:
    """Everything the generator derives from a model and its interface."""

    def __init__(self, model, interface):
        s = model.structure
        self.model = model
        self.structure = s
        self.interface = interface
        self.exps = polynomial.exponents(s.m, model.em_order)
        self.coefficient_vars = interface.by_role("coefficient")
        self.coef_index = {v.source: k for k, v in enumerate(self.coefficient_vars)}
        self.tables = PAPER_TABLES.get(tuple(model.alpha))
        problems = []
        model_names = [n for var in s.em_vars for n in s.em_coefficient_names(var, model.em_order)]
        model_names += s.dynamic_names()
        missing = [n for n in model_names if n not in self.coef_index]
        extra = [n for n in self.coef_index if n not in set(model_names)]
        if missing:
            problems.append(f"interface lacks coefficient parameter(s) {', '.join(missing)}")
        if extra:
            problems.append(f"interface has coefficient(s) {', '.join(extra)} the model does "
                            f"not have")
        values = dict(model.dynamic_coefficients)
        for table in model.em_coefficients.values():
            values.update(table)
        wrong = [v.source for v in self.coefficient_vars
                 if v.source in values and v.start != values[v.source]]
        if wrong:
            problems.append(f"interface start value(s) of {', '.join(wrong)} differ from the "
                            f"model's coefficients")
        if interface.kind != "eme":
            problems.append(f"interface kind is {interface.kind!r}; expected 'eme'")
        steps = interface.by_role("step")
        if len(steps) != 1:
            problems.append(f"interface has {len(steps)} 'step' parameter(s); expected one "
                            f"(dt_max)")
        self.n_linear_outputs = len(interface.by_role("linear"))
        idents = {}
        for v in self.coefficient_vars:
            idents.setdefault(_coefficient_identifier(v.source), []).append(v.source)
        clashes = [names for names in idents.values() if len(names) > 1]
        if clashes:
            problems.append("coefficients " + "; ".join(", ".join(shown(n) for n in names)
                                                        for names in clashes)
                            + " give the same C enumerator")
        if problems:
            raise FMUBuildError("native FMU generator: " + "; ".join(problems))

    def table(self, kind):
        """Where the paper lists coefficients of *kind* ("em" or "dynamic") for this alpha."""
        if self.tables is None:
            return "paper notation"
        return "cf. paper " + self.tables[0 if kind == "em" else 1]


def _header_comment(ctx):
    m = ctx.model
    lines = [
        f"Model: {m.name}",
        f"States x: {', '.join(m.states)}; inputs u: {', '.join(m.inputs)}; outputs y: "
        f"{', '.join(m.outputs)}",
        f"Scheduling variables alpha: {', '.join(m.alpha)} (free deviations: "
        f"{', '.join(ctx.structure.free_vars)})",
        f"Manifold polynomials of total degree {m.em_order}; "
        + ("physical interface with normalisation ranges" if m.scaling is not None
           else "normalised interface (paper units)"),
        "Integration: ceil(h / dt_max) equal classical RK4 sub-steps per communication step "
        "h, inputs held (parameter dt_max)",
    ]
    out = []
    for line in lines:
        wrapped = textwrap.wrap(_comment(line), width=92)
        out.append(" * " + wrapped[0])
        out.extend(" *   " + more for more in wrapped[1:])
    return "\n".join(out)


def _sizes(ctx):
    s, m = ctx.structure, ctx.model
    n_linear = s.n * s.n + s.n * s.m + len(m.outputs) * s.n + len(m.outputs) * s.m
    rows = [
        ("NX", s.n, "states: " + ", ".join(s.states)),
        ("NU", s.m, "inputs: " + ", ".join(s.inputs)),
        ("NZ", s.n + s.m, "z = [x, u]"),
        ("NALPHA", s.m, "scheduling variables: " + ", ".join(s.alpha)),
        ("NFREE", len(s.free_pos), "free variables: " + ", ".join(s.free_vars)),
        ("NY", len(m.outputs), "outputs: " + ", ".join(m.outputs)),
        ("NYO", len(s.output_only), "outputs that are not states: "
         + (", ".join(s.output_only) or "none")),
        ("N_MANIFOLD", len(s.em_vars), "manifold polynomials: " + ", ".join(s.em_vars)),
        ("N_TERMS", len(ctx.exps), f"terms of a total-degree-{m.em_order} polynomial in "
         f"{s.m} variables"),
        ("N_DYN_TERMS", s.n_dyn_terms, f"terms of every G/H entry (dynamic degree "
         f"{s.dynamic_degree}: alpha_1..alpha_m, 1, then higher terms)"),
        ("MAX_POWER", max(int(ctx.exps.max(initial=0)), s.dynamic_degree, 0),
         "highest power of one alpha"),
        ("N_COEFFICIENTS", len(ctx.coefficient_vars), "tunable coefficients"),
        ("N_LINEAR", n_linear, "entries of A, B, C, D"),
        ("N_LINEAR_OUTPUTS", ctx.n_linear_outputs, "FMU outputs of the linear model"),
        ("N_VARIABLES", len(ctx.interface.variables), "FMU variables (value references "
         "0..N-1)"),
        ("HAS_SCALING", int(m.scaling is not None), "1: inputs/outputs in physical units"),
    ]
    width = max(len(r[0]) for r in rows) + 1
    lines = [f"#define {name.ljust(width)}{value} {_note(text)}" for name, value, text in rows]
    return "\n".join(lines)


def _coefficients(ctx):
    s, m = ctx.structure, ctx.model
    g_names, h_names = s.dynamic_names_grid()
    what = {}
    for r, var in enumerate(s.em_vars):
        for name, e in zip(s.em_coefficient_names(var, m.em_order), ctx.exps):
            what[name] = (f"{var}_e manifold, {_term_text(m.alpha, e)} (Eq. 12, "
                          f"{ctx.table('em')})")
    for kind, grid in (("state", g_names), ("output", h_names)):
        for i, row in enumerate(grid):
            for j, entry in enumerate(row):
                letter, q, mr, mc = s.entry_of_free(kind, i, j)
                for t, name in enumerate(entry):
                    term = (f"x {m.alpha[t]}" if t < s.m else "constant" if t == s.m
                            else f"x {_term_text(m.alpha, s.dyn_exps[t])}")
                    what[name] = (f"{letter}{mr + 1}{mc + 1}(alpha) {term} term (Eq. 13/16, "
                                  f"{ctx.table('dynamic')})")
    enum_lines = []
    for k, v in enumerate(ctx.coefficient_vars):
        ident = _coefficient_identifier(v.source)
        note = f"{v.source} = {v.start!r}: {what[v.source]}"
        line = f"    {ident} = {k}, {_note(note)}"
        if len(line) > 100:  # long note: on its own lines above the enumerator
            line = _block(note, indent="    ") + f"\n    {ident} = {k},"
        enum_lines.append(line)
    return "\n".join([
        "/* Coefficients (paper notation; also tunable parameters of the FMU). The FMU",
        " * variable table gives their start values; the enumerators name their slots. */",
        "enum CoefficientIndex {",
        *enum_lines,
        "};",
    ])


def _structure(ctx):
    s, m = ctx.structure, ctx.model
    z = s.z_names
    lines = [_block("Position in z = [x, u] of every scheduling variable (alpha order)."),
             "static const int ALPHA_POS[NALPHA] = {",
             _array([_item(p, z[p]) for p in s.alpha_pos]), "};", "",
             _block("Position in z of every free variable (deviation not identically zero)."),
             "static const int FREE_POS[NFREE] = {",
             _array([_item(p, z[p]) for p in s.free_pos]), "};", "",
             _block("Exponent rows of the manifold polynomials (lexicographic, the paper's "
                    "table order)."),
             "static const int EXPONENTS[N_TERMS][NALPHA] = {",
             _array(["{" + ", ".join(str(int(v)) for v in e) + "}" for e in ctx.exps],
                    per_line=8), "};", "",
             _block("Coefficient slot of every manifold term, one row per polynomial (free "
                    "variables, then outputs that are not states)."),
             "static const int EM_COEFFICIENT[N_MANIFOLD][N_TERMS] = {"]
    rows = []
    for var in s.em_vars:
        idents = [_coefficient_identifier(n) for n in s.em_coefficient_names(var, m.em_order)]
        # never break an identifier (long variable names give long enumerators)
        body = textwrap.wrap(", ".join(idents), width=88, break_long_words=False,
                             break_on_hyphens=False)
        rows.append(f"    {_note(var + '_e')}\n    {{" + "\n     ".join(body) + "}")
    lines.append(",\n".join(rows))
    lines.append("};")
    g_names, h_names = s.dynamic_names_grid()

    def grid_text(grid, label):
        out = []
        for i, row in enumerate(grid):
            entries = ["{" + ", ".join(_coefficient_identifier(t) for t in entry) + "}"
                       for entry in row]
            out.append(f"    {_note(label[i])} {{" + ", ".join(entries) + "}")
        return ",\n".join(out)

    lines += ["", _block("Exponent rows of the dynamic basis: [alpha_1 .. alpha_m, 1] (the "
                         "paper's affine terms), then the terms of degree >= 2."),
              "static const int DYN_EXPONENTS[N_DYN_TERMS][NALPHA] = {",
              _array(["{" + ", ".join(str(int(v)) for v in e) + "}" for e in s.dyn_exps],
                     per_line=8), "};", ""]
    lines += [_block("Slots of the basis terms of G = identified columns of [A B]: "
                     "[state row][free variable][term]."),
              "static const int G_COEFFICIENT[NX][NFREE][N_DYN_TERMS] = {",
              grid_text(g_names, [f"d {x}/dt" for x in s.states]), "};", ""]
    lines += [_block("The same for H = identified columns of [C D] (outputs that are not "
                     "states)."),
              "static const int H_COEFFICIENT[NYO > 0 ? NYO : 1][NFREE][N_DYN_TERMS] = {"]
    if h_names:
        lines.append(grid_text(h_names, list(s.output_only)))
    else:
        lines.append("    {{" + ", ".join("{" + ", ".join(["0"] * s.n_dyn_terms) + "}"
                                          for _ in s.free_pos) + "}} /* unused */")
    lines.append("};")
    out_state = [s.states.index(o) if o in s.states else -1 for o in m.outputs]
    out_only = [s.output_only.index(o) if o in s.output_only else -1 for o in m.outputs]
    state_alpha = [s.alpha.index(x) if x in s.alpha else -1 for x in s.states]
    state_row = [s.em_vars.index(x) if x in s.em_vars else -1 for x in s.states]
    lines += ["", _block("Per output: the state it is (or -1), its row among the outputs that "
                         "are not states (or -1)."),
              "static const int OUTPUT_STATE[NY] = {" + ", ".join(map(str, out_state)) + "};",
              "static const int OUTPUT_ONLY[NY] = {" + ", ".join(map(str, out_only)) + "};",
              "", "/* Per state: its alpha index (or -1), its manifold row (or -1). */",
              "static const int STATE_ALPHA[NX] = {" + ", ".join(map(str, state_alpha)) + "};",
              "static const int STATE_EM_ROW[NX] = {" + ", ".join(map(str, state_row)) + "};"]
    # steady state: the scheduling states are unknown; the free inputs give the equations
    unknown = [k for k, pos in enumerate(s.alpha_pos) if pos < s.n]
    eq_rows = [s.em_vars.index(name) for name in s.free_vars if name in s.inputs]
    targets = [s.inputs.index(s.em_vars[r]) for r in eq_rows]
    if len(unknown) != len(eq_rows):
        raise FMUBuildError(f"native FMU generator: {len(unknown)} scheduling state(s) but "
                            f"{len(eq_rows)} free input(s); the steady state is not square")
    n_starts = newton.n_starts(len(unknown))
    lines += ["", _block("Steady state: scheduling states to solve for, from the manifold "
                         "equations u_j = u_je(alpha) of the free inputs "
                         "(EMEModel.steady_alpha_for_inputs)."),
              f"#define N_UNKNOWN {len(unknown)} "
              + _note(", ".join(s.alpha[k] for k in unknown) or "none: alpha holds inputs only"),
              f"#define STEADY_MAX_ROOTS {n_starts} /* one per Newton start */"]
    if unknown:
        lines += ["#if N_UNKNOWN > 0",
                  "static const int UNKNOWN_ALPHA[N_UNKNOWN] = {"
                  + ", ".join(_item(k, s.alpha[k]) for k in unknown) + "};",
                  "static const int STEADY_ROW[N_UNKNOWN] = {"
                  + ", ".join(_item(r, s.em_vars[r] + "_e") for r in eq_rows) + "};",
                  "static const int STEADY_INPUT[N_UNKNOWN] = {"
                  + ", ".join(_item(t, s.inputs[t]) for t in targets) + "};",
                  "#endif"]
    lines += ["", "/* Names for messages. */",
              "static const char *const STATE_NAMES[NX] = {"
              + ", ".join(c_string(x) for x in s.states) + "};",
              "static const char *const ALPHA_NAMES[NALPHA] = {"
              + ", ".join(c_string(x) for x in s.alpha) + "};",
              "#if N_UNKNOWN > 0",
              "static const char *const INPUT_NAMES[NU] = {"
              + ", ".join(c_string(x) for x in s.inputs) + "};",
              "#endif"]
    return "\n".join(lines)


def _scaling(ctx):
    m = ctx.model
    if m.scaling is None:
        lows = highs = out_lows = out_highs = []
        head = ("No physical scaling (paper preset): the FMU inputs and outputs are "
                "normalised.")
    else:
        lows = [m.scaling.ranges[u][0] for u in m.inputs]
        highs = [m.scaling.ranges[u][1] for u in m.inputs]
        out_lows = [m.scaling.ranges[o][0] for o in m.outputs]
        out_highs = [m.scaling.ranges[o][1] for o in m.outputs]
        head = ("Normalisation x_n = (x - low) / (high - low), physical units "
                "(Normalisation ranges of the model file).")
    lines = [*_input_rules(ctx), "", _block(head)]
    if m.scaling is not None:
        lines += [_double_array("static const double INPUT_LOW[NU]", lows, m.inputs),
                  _double_array("static const double INPUT_HIGH[NU]", highs, m.inputs),
                  _double_array("static const double OUTPUT_LOW[NY]", out_lows, m.outputs),
                  _double_array("static const double OUTPUT_HIGH[NY]", out_highs, m.outputs)]
    return "\n".join(lines)


def _input_rules(ctx):
    """Allowed and identified ranges of every input, as the Python slave's InputGuard."""
    m = ctx.model
    hard_low, hard_high, soft_low, soft_high, units = [], [], [], [], []
    # the numbers of the one EME input policy (eme/domain.py), as simulate and the Python slave
    for name, rng in zip(m.inputs, eme_domain.input_ranges(m)):
        var = [v for v in ctx.interface.by_role("input") if v.source == name][0]
        values = (rng.hard_low, rng.hard_high, rng.soft_low, rng.soft_high)
        unit = "(normalised)" if m.scaling is None else var.unit
        for target, value in zip((hard_low, hard_high, soft_low, soft_high), values):
            target.append(value)
        units.append(unit)

    def row(label, values):
        return _double_array(f"static const double {label}[NU]", values, m.inputs)

    return ["/* Input checks (FMU units): outside HARD the step is rejected, outside SOFT (the",
            " * identified range) the model extrapolates with a warning; the hard range is the",
            " * identified one widened by DOMAIN_MARGIN of its span. */",
            f"#define INPUT_PHYSICAL {int(m.scaling is not None)} /* 1: negative inputs are "
            f"rejected (fuel flow, area) */",
            row("INPUT_HARD_LOW", hard_low), row("INPUT_HARD_HIGH", hard_high),
            row("INPUT_SOFT_LOW", soft_low), row("INPUT_SOFT_HIGH", soft_high),
            "static const char *const INPUT_UNIT_TEXT[NU] = {"
            + ", ".join(c_string(u) for u in units) + "};"]


def _domain(ctx):
    m = ctx.model
    lows = [m.domain[a][0] for a in m.alpha]
    highs = [m.domain[a][1] for a in m.alpha]
    return "\n".join([
        "/* Identified domain of the scheduling variables (normalised). */",
        _double_array("static const double DOMAIN_LOW[NALPHA]", lows, m.alpha),
        _double_array("static const double DOMAIN_HIGH[NALPHA]", highs, m.alpha),
    ])


def _double_array(declaration, values, names):
    """``static const double NAME[N] = {...};`` with a comment per value, wrapped."""
    items = [_item(c_double(v), n) for v, n in zip(values, names)]
    line = f"{declaration} = {{" + ", ".join(items) + "};"
    if len(line) <= 100:
        return line
    return f"{declaration} = {{\n" + ",\n".join("    " + i for i in items) + "\n};"


def _linear_index(source, n, m, r):
    match = _MATRIX_SOURCE.match(source)
    if not match:
        raise FMUBuildError(f"linear output source {source!r}; expected 'A[i,j]' .. 'D[i,j]'")
    letter, i, j = match.group(1), int(match.group(2)), int(match.group(3))
    shapes = {"A": (n, n), "B": (n, m), "C": (r, n), "D": (r, m)}
    offset = 0
    for key in "ABCD":
        rows, cols = shapes[key]
        if key == letter:
            if not (0 <= i < rows and 0 <= j < cols):
                raise FMUBuildError(f"linear output {source} outside {letter} ({rows}x{cols})")
            return offset + i * cols + j
        offset += rows * cols
    raise FMUBuildError(f"linear output source {source!r}")  # pragma: no cover


def _variables(ctx):
    s, m = ctx.structure, ctx.model
    roles = {"input": "ROLE_INPUT", "output": "ROLE_OUTPUT", "output_norm": "ROLE_OUTPUT_NORM",
             "alpha": "ROLE_ALPHA", "linear": "ROLE_LINEAR", "coefficient": "ROLE_COEFFICIENT",
             "step": "ROLE_STEP", "scale_low": "ROLE_CONSTANT", "scale_high": "ROLE_CONSTANT"}
    rows, input_vr = [], [None] * s.m
    for v in ctx.interface.variables:
        if v.role not in roles:
            raise FMUBuildError(f"FMU variable {v.name}: role {v.role!r} is not supported by "
                                f"the native EME FMU")
        if v.role == "input":
            index = m.inputs.index(v.source)
            input_vr[index] = v.value_reference
        elif v.role in ("output", "output_norm"):
            index = m.outputs.index(v.source)
        elif v.role == "alpha":
            index = m.alpha.index(v.source)
        elif v.role == "linear":
            index = _linear_index(v.source, s.n, s.m, len(m.outputs))
        elif v.role == "coefficient":
            index = ctx.coef_index[v.source]
        else:
            index = 0
        start = c_double(v.start) if v.start is not None else "0.0"
        rows.append(f"    /* {int(v.value_reference):3d} */ {{{c_string(v.name)}, {roles[v.role]}, "
                    f"{index}, {start}, {c_string(v.unit)}}}")
    if any(vr is None for vr in input_vr):
        raise FMUBuildError("native FMU generator: interface lacks an input variable for "
                            + ", ".join(u for u, vr in zip(m.inputs, input_vr) if vr is None))
    return "\n".join([
        _block("Every FMU variable, indexed by value reference (the order of the "
               "FmuInterface shared with the Python EME FMU)."),
        "static const Variable VARIABLES[N_VARIABLES] = {",
        ",\n".join(rows),
        "};",
        "",
        "/* Value reference of every model input. */",
        "static const int INPUT_VR[NU] = {" + ", ".join(str(v) for v in input_vr) + "};",
    ])


def generate_model_source(model, interface, guid, template_path=None):
    """C source of ``eme_model.c`` for *model*.

    Parameters
    ----------
    model : eme_cosim.eme.model.EMEModel
        The model (coefficients, scaling and structure are baked in).
    interface : eme_cosim.fmu.interface.FmuInterface
        The FMU variables (shared with the Python EME FMU).
    guid : str
        The modelDescription GUID (checked by ``fmi2Instantiate``).
    template_path : path-like, optional
        Default ``fmu_src/native/eme_model.c.in``.

    Returns
    -------
    str
        The C source.

    Raises
    ------
    FMUBuildError
        If the interface and the model disagree, the template is missing or a placeholder
        is left unfilled.
    """
    if not (isinstance(guid, str) and _GUID.match(guid)):
        raise FMUBuildError(f"native FMU generator: GUID is {shown(guid)}; expected 1-63 "
                            f"characters among letters, digits and '{{}}_.-'")
    ctx = _Context(model, interface)
    path = pathlib.Path(template_path) if template_path else NATIVE_SOURCE_DIR / TEMPLATE_NAME
    try:
        template = path.read_text()
    except OSError as exc:
        raise FMUBuildError(f"cannot read the C template {path}: {exc}") from None
    fill = {
        "MODEL_IDENTIFIER_COMMENT": _comment(interface.model_identifier),
        "MODEL_IDENTIFIER_STRING": c_string(interface.model_identifier),
        "GUID_STRING": c_string(guid),
        "HEADER_COMMENT": _header_comment(ctx),
        "SIZES": _sizes(ctx),
        "DOMAIN_MARGIN": c_double(eme_domain.DOMAIN_MARGIN),
        "SUBSTEP_SLACK": c_double(SUBSTEP_SLACK),
        "STEADY_TOL": c_double(newton.STEADY_TOL),
        "STEADY_ACCEPT": c_double(newton.STEADY_ACCEPT),
        "STEADY_MAX_ITER": str(int(newton.STEADY_MAX_ITER)),
        "STEADY_STARTS_1D": str(int(newton.STEADY_STARTS_1D)),
        "STEADY_STARTS_PER_DIM": str(int(newton.STEADY_STARTS_PER_DIM)),
        "STEADY_INSIDE_SLACK": c_double(newton.STEADY_INSIDE_SLACK),
        "ROOT_ATOL": c_double(newton.ROOT_ATOL),
        "ROOT_RTOL": c_double(newton.ROOT_RTOL),
        "STEP_FLOOR": c_double(newton.STEP_FLOOR),
        "COEFFICIENTS": _coefficients(ctx),
        "STRUCTURE": _structure(ctx),
        "SCALING": _scaling(ctx),
        "DOMAIN": _domain(ctx),
        "VARIABLES": _variables(ctx),
    }
    used = set(_PLACEHOLDER.findall(template))
    unknown = sorted(used - set(fill))
    if unknown:
        raise FMUBuildError(f"C template {path} has unknown placeholder(s) {unknown}")
    text = _PLACEHOLDER.sub(lambda mt: fill[mt.group(1)], template)
    LOG.debug("generated %d lines of C for %s", text.count("\n"), interface.model_identifier)
    return text
