"""Float sums added in one fixed order, left to right, on every Python version.

Python 3.12's builtin ``sum`` of floats is compensated (Neumaier), 3.11's adds left to
right, so ``sum`` of the same floats can differ by an ulp between the two, and the engine
and the EME runtime would give results that are not bit-identical across Python versions
(and not the C FMUs', which add left to right). The engine (thermo, solver, transient), the
EME float kernels (``eme.integrate``) and the Python EME FMU's slave add through these two
functions instead. Both equal Python 3.11's ``sum`` bit for bit (it adds from 0, and
``0 + x == x``). Plain loops: on 2- to 9-element vectors they cost about as much as
``sum(map(mul, a, b))``.
"""


def dot(a, b):
    """``a_0 b_0 + a_1 b_1 + ...`` added left to right.

    Parameters
    ----------
    a, b : sequence of float
        Equal-length vectors (the shorter one ends the sum).

    Returns
    -------
    float
    """
    total = 0.0
    for p, q in zip(a, b):
        total += p * q
    return total


def total(values):
    """``v_0 + v_1 + ...`` added left to right (0.0 for none)."""
    result = 0.0
    for v in values:
        result += v
    return result
