"""Text tables of a model's coefficients, laid out like the paper's Tables 2, 4, 5 and 6.

Manifold table: one ``Coef | Result`` column pair per manifold variable, rows in exponent
order (``k_00 .. k_40``). Dynamic table: one column pair per equation (each state derivative,
then each output that is not a state), the entries of that row in matrix order.
"""

from .polynomial import coefficient_names


def _side_by_side(title, columns):
    """*columns*: list of (heading, [(name, value), ...])."""
    width = 24
    rows = max(len(c[1]) for c in columns)
    lines = [title, "".join(f"{h:<{width}}" for h, _ in columns).rstrip(),
             "".join(f"{'Coef':<10}{'Result':<{width - 10}}" for _ in columns).rstrip()]
    for r in range(rows):
        cells = []
        for _, entries in columns:
            if r < len(entries):
                name, value = entries[r]
                text = f"{value:.4f}" if abs(value) >= 1e-3 or value == 0 else f"{value:.3e}"
                cells.append(f"{name:<10}{text:<{width - 10}}")
            else:
                cells.append(" " * width)
        lines.append("".join(cells).rstrip())
    return "\n".join(lines)


def format_model(model):
    """The manifold and dynamic tables of *model* as text."""
    s = model.structure
    alpha = ", ".join(model.alpha)
    em_cols = []
    for var in s.em_vars:
        names = coefficient_names(var, s.m, model.em_order)
        em_cols.append((f"{var}e", [(n, model.em_coefficients[var][n]) for n in names]))
    g_names, h_names = s.dynamic_names_grid()
    dyn_cols = []
    for i, row in enumerate(g_names):
        dyn_cols.append((f"d{s.states[i]}/dt",
                         [(n, model.dynamic_coefficients[n]) for e in row for n in e]))
    for r, row in enumerate(h_names):
        dyn_cols.append((s.output_only[r],
                         [(n, model.dynamic_coefficients[n]) for e in row for n in e]))
    scaling = "none (data as given)" if model.scaling is None else "min-max " + ", ".join(
        f"{k} [{lo:.6g}, {hi:.6g}]" for k, (lo, hi) in model.scaling.ranges.items())
    head = (f"EME model {model.name}: states {', '.join(model.states)}; inputs "
            f"{', '.join(model.inputs)}; outputs {', '.join(model.outputs)}\n"
            f"scaling: {scaling}")
    return "\n\n".join([
        head,
        _side_by_side(f"The coefficients of the EM (alpha = [{alpha}]), order "
                      f"{model.em_order}", em_cols),
        _side_by_side(f"The coefficients of the EME (alpha = [{alpha}]) model, dynamic "
                      f"degree {model.dynamic_degree}"
                      + (" (affine, Eq. 13/16)" if model.dynamic_degree == 1 else
                         " (k_<entry>_x<exponents of alpha>: terms of degree >= 2)"),
                      dyn_cols),
    ])
