"""Truncated Taylor series (jets) for exact higher derivatives of numpy code (Taylor-mode AD).

A :class:`Jet` holds coefficients ``c[k]`` of sum_k c_k t^k, k = 0..K, over any array shape.
It takes part in numpy ufuncs (``np.exp(jet)``), so field code written with the ufuncs below
differentiates to any order with no change. Recurrences: Griewank & Walther, *Evaluating
Derivatives*, ch. 13.
"""

from __future__ import annotations

import math

import numpy as np


def _cauchy(a: np.ndarray, b: np.ndarray, k: int) -> np.ndarray:
    return sum(a[j] * b[k - j] for j in range(k + 1))


class Jet:
    """sum_k c[k] t^k, truncated at degree ``len(c) - 1``; constants broadcast into it."""

    __array_priority__ = 1000

    def __init__(self, coefficients) -> None:
        self.c = np.asarray(coefficients)

    @classmethod
    def variable(cls, value, direction, degree: int) -> "Jet":
        """The jet of t -> value + t * direction."""
        value = np.asarray(value)
        c = np.zeros((degree + 1,) + np.broadcast_shapes(value.shape, np.shape(direction)), dtype=value.dtype)
        c[0] = value
        if degree >= 1:
            c[1] = direction
        return cls(c)

    @property
    def degree(self) -> int:
        return self.c.shape[0] - 1

    def derivatives(self) -> np.ndarray:
        """d^k/dt^k at t = 0, k = 0..K (the coefficients times k!)."""
        factorial = np.array([math.factorial(k) for k in range(self.degree + 1)], dtype=float)
        return self.c * factorial.reshape((-1,) + (1,) * (self.c.ndim - 1))

    def _lift(self, other) -> np.ndarray:
        if isinstance(other, Jet):
            return other.c
        other = np.asarray(other)
        c = np.zeros((self.degree + 1,) + other.shape, dtype=np.result_type(other, self.c))
        c[0] = other
        return c

    def sum(self, axis: int) -> "Jet":
        """The sum over ``axis`` of the jet's value shape."""
        return Jet(self.c.sum(axis=axis + 1 if axis >= 0 else axis))

    def __getitem__(self, key) -> "Jet":
        key = key if isinstance(key, tuple) else (key,)
        return Jet(self.c[(slice(None),) + key])

    def __array_ufunc__(self, ufunc, method, *inputs, **kwargs):
        if method == "reduce" and ufunc is np.add and len(inputs) == 1:
            axis = kwargs.get("axis", 0)
            if not isinstance(axis, int) or set(kwargs) - {"axis"}:
                return NotImplemented
            return Jet(np.add.reduce(self.c, axis=axis + 1 if axis >= 0 else axis))
        if method != "__call__" or kwargs or ufunc not in _UFUNCS:
            return NotImplemented
        coeffs = [self._lift(x) for x in inputs]
        ndim = max(c.ndim for c in coeffs)
        coeffs = [c.reshape(c.shape[:1] + (1,) * (ndim - c.ndim) + c.shape[1:]) for c in coeffs]
        return Jet(_UFUNCS[ufunc](*coeffs))

    def __add__(self, o):
        return np.add(self, o)

    def __radd__(self, o):
        return np.add(o, self)

    def __sub__(self, o):
        return np.subtract(self, o)

    def __rsub__(self, o):
        return np.subtract(o, self)

    def __mul__(self, o):
        return np.multiply(self, o)

    def __rmul__(self, o):
        return np.multiply(o, self)

    def __truediv__(self, o):
        return np.true_divide(self, o)

    def __rtruediv__(self, o):
        return np.true_divide(o, self)

    def __neg__(self):
        return np.negative(self)

    def __pow__(self, r):
        if isinstance(r, Jet):
            return NotImplemented
        return Jet(_power(self.c, float(r)))


def _add(a, b):
    return a + b


def _sub(a, b):
    return a - b


def _mul(a, b):
    a, b = np.broadcast_arrays(a, b)
    return np.stack([_cauchy(a, b, k) for k in range(a.shape[0])])


def _div(a, b):
    a, b = np.broadcast_arrays(a, b)
    c = np.empty(a.shape, dtype=np.result_type(a, b))
    for k in range(a.shape[0]):
        c[k] = (a[k] - sum(b[j] * c[k - j] for j in range(1, k + 1))) / b[0]
    return c


def _exp(a):
    y = np.empty_like(a)
    y[0] = np.exp(a[0])
    for k in range(1, a.shape[0]):
        y[k] = sum(j * a[j] * y[k - j] for j in range(1, k + 1)) / k
    return y


def _sincos(a):
    s, c = np.empty_like(a), np.empty_like(a)
    s[0], c[0] = np.sin(a[0]), np.cos(a[0])
    for k in range(1, a.shape[0]):
        s[k] = sum(j * a[j] * c[k - j] for j in range(1, k + 1)) / k
        c[k] = -sum(j * a[j] * s[k - j] for j in range(1, k + 1)) / k
    return s, c


def _tanh(a):
    y, z = np.empty_like(a), np.empty_like(a)  # z = 1 - y^2 = dy/da
    y[0] = np.tanh(a[0])
    z[0] = 1.0 - y[0] ** 2
    for k in range(1, a.shape[0]):
        y[k] = sum(j * a[j] * z[k - j] for j in range(1, k + 1)) / k
        z[k] = -_cauchy(y, y, k)
    return y


def _power(a, r: float):
    y = np.empty_like(a, dtype=np.result_type(a, float))
    y[0] = a[0] ** r
    for k in range(1, a.shape[0]):
        y[k] = sum((r * j - (k - j)) * a[j] * y[k - j] for j in range(1, k + 1)) / (k * a[0])
    return y


_UFUNCS = {
    np.add: _add,
    np.subtract: _sub,
    np.multiply: _mul,
    np.true_divide: _div,
    np.negative: np.negative,
    np.exp: _exp,
    np.sin: lambda a: _sincos(a)[0],
    np.cos: lambda a: _sincos(a)[1],
    np.tanh: _tanh,
    np.sqrt: lambda a: _power(a, 0.5),
    np.square: lambda a: _mul(a, a),
}
