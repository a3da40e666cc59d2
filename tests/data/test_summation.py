"""Sums left to right (eme_cosim/data/summation.py): Python 3.11's ``sum``, on every version."""

import ast
import pathlib

from eme_cosim.data.summation import dot, total

ROOT = pathlib.Path(__file__).resolve().parents[2]


def _left_to_right(values):
    result = 0.0
    for v in values:
        result = result + v
    return result


def test_total_adds_left_to_right_not_compensated():
    # Python 3.12's compensated sum gives 1.0 here, 3.11's (and C's loop) 0.9999999999999999
    assert total([0.1] * 10) == 0.9999999999999999
    assert total([1e16, 1.0, -1e16]) == 0.0            # compensated: 1.0
    assert total([]) == 0.0


def test_dot_adds_the_products_left_to_right():
    a, b = [1e16, 1.0, -1e16], [1.0, 1.0, 1.0]
    assert dot(a, b) == 0.0
    a, b = [0.1, 0.7, 0.3], [3.0, 1.1, 2.9]
    assert dot(a, b) == _left_to_right([p * q for p, q in zip(a, b)])


def test_engine_and_python_fmu_slaves_call_no_builtin_sum():
    """The engine and the slaves add through data.summation (3.12's builtin sum of floats
    rounds differently from 3.11's and from the C FMUs'), as do the EME float kernels and
    the manifold-order selections (a sum of held-out errors picks the order: an ulp must not
    change the model between Python versions)."""
    files = [*sorted((ROOT / "eme_cosim" / "engine").glob("*.py")),
             *sorted((ROOT / "fmu_src").glob("*.py")),
             ROOT / "eme_cosim" / "eme" / "manifold_fit.py"]
    calls = []
    for path in files:
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.Call) and isinstance(node.func, ast.Name) \
                    and node.func.id == "sum":
                calls.append(f"{path.relative_to(ROOT)}:{node.lineno}")
    assert calls == []
    kernels = (ROOT / "eme_cosim" / "eme" / "integrate.py").read_text()
    assert "sum(map(" not in kernels
