"""One namespace of elementary functions for numpy arrays and UFL expressions.

Every closure in fem-tfm is written once against ``ops`` and evaluated either on numpy arrays
(tables, plots, tests) or on UFL expressions (weak forms). ``ops_for(*args)`` picks the namespace
from the arguments: UFL as soon as one argument is a UFL expression, numpy otherwise.

Both branches of ``where`` are always evaluated (numpy computes both arrays, UFL's ``conditional``
compiles both), so callers must keep each branch finite everywhere; see ``fem_tfm.walls``.
"""
from types import SimpleNamespace

import numpy as np
from scipy import special as _sp

FUNCTIONS = ("sqrt", "exp", "erf", "atan", "maximum", "minimum", "where", "lt", "gt", "dot")


def _namespace(name, *functions):
    return SimpleNamespace(name=name, **dict(zip(FUNCTIONS, functions, strict=True)))


numpy_ops = _namespace("numpy", np.sqrt, np.exp, _sp.erf, np.arctan, np.maximum, np.minimum, np.where,
                       np.less, np.greater, lambda a, b: np.sum(np.asarray(a) * np.asarray(b), axis=-1))


def _ufl_ops():
    import ufl

    return _namespace("ufl", ufl.sqrt, ufl.exp, ufl.erf, ufl.atan, ufl.max_value, ufl.min_value,
                      ufl.conditional, ufl.lt, ufl.gt, ufl.dot)


_ufl_cache = []


def ufl_ops():
    """The UFL namespace (imported lazily so numpy-only use never loads UFL)."""
    if not _ufl_cache:
        _ufl_cache.append(_ufl_ops())
    return _ufl_cache[0]


def is_ufl(x):
    try:
        from ufl.core.expr import Expr
    except ImportError:  # pragma: no cover
        return False
    return isinstance(x, Expr)


def ops_for(*args):
    """numpy_ops unless one of ``args`` is a UFL expression."""
    return ufl_ops() if any(is_ufl(a) for a in args) else numpy_ops
