"""Conversion of CasADi SX functions to SymPy by walking their algorithm.

The conversion reads the instruction list of an ``SXFunction`` (``instruction_id``,
``instruction_input``, ``instruction_output``, ``instruction_constant``) and rebuilds every
operation in SymPy. Calls to embedded CasADi functions (the coefficient tables of the yacht
model appear as such call nodes, e.g. ``keel_cl_bspline``) become undefined SymPy functions of
the call's arguments; the CasADi function behind each one is kept in a registry so that
values and derivatives of the tables can be evaluated numerically later
(:func:`substitute_tables`, :func:`lambdify_tables`).

Two rewritings are applied during the walk:

- ``atan2(sin(z), cos(z))`` becomes ``z`` (the model wraps angles to ``[-pi, pi)`` before a
  table look-up; the wrap is the identity on that interval and has unit derivative
  everywhere except at the cut, so the local analysis is unchanged);
- floating-point constants become exact rationals of their shortest decimal representation
  (``exact=True``), so that symbolic simplification and exact ranks are possible.
"""

from __future__ import annotations

import functools
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field

import casadi as ca
import numpy as np
import sympy as sp

__all__ = [
    "Conversion",
    "TableFunction",
    "function_to_sympy",
    "lambdify_tables",
    "substitute_tables",
    "sx_to_sympy",
    "table_name",
]


def table_name(casadi_name: str) -> str:
    """Default SymPy name of a called CasADi function.

    The interpolant suffixes of :mod:`sailnav.model.tables` are dropped and the foil tables
    get coefficient names: ``keel_cl_bspline`` -> ``C_L_keel``, ``sail_cd_bspline`` ->
    ``C_D_sail``, ``hull_resistance_bspline`` -> ``F_rh``. A function of several outputs
    is named with its output's index in brackets: a foil's pair of coefficients,
    ``sail_clcd_bspline[0]`` -> ``C_L_sail`` and ``[1]`` -> ``C_D_sail``; another,
    ``name[j]`` -> ``name_j``. Other names are kept.
    """
    name, output = casadi_name, None
    if name.endswith("]") and "[" in name:
        name, _, index = name[:-1].rpartition("[")
        output = int(index)
    for suffix in ("_bspline", "_coef"):
        if name.endswith(suffix):
            name = name[: -len(suffix)]
    if name.endswith("_clcd") and output in (0, 1):
        return f"{('C_L', 'C_D')[output]}_{name[: -len('_clcd')]}"
    if output is not None:
        return f"{name}_{output}"
    if name == "hull_resistance":
        return "F_rh"
    for coef, label in (("_cl", "C_L"), ("_cd", "C_D")):
        if name.endswith(coef):
            return f"{label}_{name[: -len(coef)]}"
    return name


@dataclass(frozen=True)
class TableFunction:
    """A CasADi function called inside a converted graph.

    Attributes
    ----------
    function
        The called CasADi function.
    output
        Index of the output nonzero (over all outputs, in order) this SymPy function returns.
    n_args
        Number of scalar arguments (input nonzeros).
    """

    function: ca.Function
    output: int
    n_args: int
    _cache: dict[tuple[int, ...], ca.Function] = field(default_factory=dict, compare=False,
                                                        repr=False)

    @functools.cached_property
    def _sym(self) -> tuple[ca.SX, ca.SX]:
        a = ca.SX.sym("a", self.n_args)
        outs = self.function.call([a[i] for i in range(self.n_args)]
                                  if self.function.n_in() == self.n_args else [a])
        flat = ca.vertcat(*[ca.vec(o) for o in outs])
        return a, flat[self.output]

    def derivative(self, orders: tuple[int, ...]) -> ca.Function:
        """The mixed partial derivative of the given orders per argument, as a function."""
        orders = tuple(orders)
        if orders not in self._cache:
            a, y = self._sym
            for i, n in enumerate(orders):
                for _ in range(n):
                    y = ca.jacobian(y, a[i])
            self._cache[orders] = ca.Function("d", [a], [y])
        return self._cache[orders]

    def __call__(self, *args: float, orders: tuple[int, ...] | None = None) -> float:
        """Evaluate the function (or a derivative) at a point."""
        orders = orders if orders is not None else (0,) * self.n_args
        return float(self.derivative(orders)(np.asarray(args, dtype=float)))


@dataclass
class Conversion:
    """Result of a conversion.

    Attributes
    ----------
    outputs
        One SymPy matrix per output of the CasADi function (structural zeros as ``0``).
    tables
        SymPy undefined-function name -> the CasADi function it stands for.
    """

    outputs: list[sp.Matrix]
    tables: dict[str, TableFunction] = field(default_factory=dict)


def _pi_multiple(value: float, max_den: int = 360) -> sp.Expr | None:
    """``q pi`` or ``q / pi`` (q rational, small denominator) when it rounds to ``value``."""
    from fractions import Fraction

    for scale, expr in ((1 / np.pi, sp.pi), (np.pi, 1 / sp.pi)):
        q = Fraction(value * scale).limit_denominator(max_den)
        if q != 0 and abs(float(q) / scale - value) <= 4 * np.spacing(abs(value)):
            return sp.Rational(q.numerator, q.denominator) * expr
    return None


def _number(value: float, exact: bool, recognize_pi: bool = True) -> sp.Expr:
    value = float(value)
    if not exact:
        return sp.Float(value)
    if value.is_integer():
        return sp.Integer(int(value))
    pi_mult = _pi_multiple(value) if recognize_pi else None
    if pi_mult is not None:
        return pi_mult
    return sp.Rational(repr(value))


def _indicator(cond: sp.Basic) -> sp.Expr:
    return sp.Piecewise((sp.Integer(1), cond), (sp.Integer(0), True))


def _condition(e: sp.Expr) -> sp.Basic:
    """The boolean a 0/1 SymPy value stands for."""
    if isinstance(e, sp.Piecewise) and len(e.args) == 2 and e.args[0][0] == 1 \
            and e.args[1][0] == 0 and e.args[1][1] == sp.true:
        return e.args[0][1]
    return sp.Ne(e, 0)


_UNARY: dict[int, Callable[[sp.Expr], sp.Expr]] = {
    ca.OP_NEG: lambda a: -a,
    ca.OP_EXP: sp.exp,
    ca.OP_LOG: sp.log,
    ca.OP_SQ: lambda a: a**2,
    ca.OP_TWICE: lambda a: 2 * a,
    ca.OP_SQRT: sp.sqrt,
    ca.OP_INV: lambda a: 1 / a,
    ca.OP_SIN: sp.sin,
    ca.OP_COS: sp.cos,
    ca.OP_TAN: sp.tan,
    ca.OP_ASIN: sp.asin,
    ca.OP_ACOS: sp.acos,
    ca.OP_ATAN: sp.atan,
    ca.OP_SINH: sp.sinh,
    ca.OP_COSH: sp.cosh,
    ca.OP_TANH: sp.tanh,
    ca.OP_ASINH: sp.asinh,
    ca.OP_ACOSH: sp.acosh,
    ca.OP_ATANH: sp.atanh,
    ca.OP_FLOOR: sp.floor,
    ca.OP_CEIL: sp.ceiling,
    ca.OP_FABS: sp.Abs,
    ca.OP_SIGN: sp.sign,
    ca.OP_ERF: sp.erf,
    ca.OP_LOG1P: lambda a: sp.log(1 + a),
    ca.OP_EXPM1: lambda a: sp.exp(a) - 1,
    ca.OP_NOT: lambda a: _indicator(sp.Not(_condition(a))),
    ca.OP_ASSIGN: lambda a: a,
}

_BINARY: dict[int, Callable[[sp.Expr, sp.Expr], sp.Expr]] = {
    ca.OP_ADD: lambda a, b: a + b,
    ca.OP_SUB: lambda a, b: a - b,
    ca.OP_MUL: lambda a, b: a * b,
    ca.OP_DIV: lambda a, b: a / b,
    ca.OP_POW: lambda a, b: a**b,
    ca.OP_CONSTPOW: lambda a, b: a**b,
    ca.OP_FMIN: sp.Min,
    ca.OP_FMAX: sp.Max,
    ca.OP_HYPOT: lambda a, b: sp.sqrt(a**2 + b**2),
    ca.OP_COPYSIGN: lambda a, b: sp.Abs(a) * sp.sign(b),
    ca.OP_FMOD: sp.Mod,
    ca.OP_LT: lambda a, b: _indicator(sp.Lt(a, b)),
    ca.OP_LE: lambda a, b: _indicator(sp.Le(a, b)),
    ca.OP_EQ: lambda a, b: _indicator(sp.Eq(a, b)),
    ca.OP_NE: lambda a, b: _indicator(sp.Ne(a, b)),
    ca.OP_AND: lambda a, b: _indicator(sp.And(_condition(a), _condition(b))),
    ca.OP_OR: lambda a, b: _indicator(sp.Or(_condition(a), _condition(b))),
    ca.OP_IF_ELSE_ZERO: lambda c, x: sp.Piecewise((x, _condition(c)), (0, True)),
}


def function_to_sympy(f: ca.Function, args: Sequence[Sequence[sp.Expr]] | None = None, *,
                      rename: Callable[[str], str] = table_name, exact: bool = True,
                      recognize_pi: bool = True, unwrap_angles: bool = True) -> Conversion:
    """Convert an SX function to SymPy.

    Parameters
    ----------
    f
        A CasADi function; an MX function is expanded to SX first.
    args
        SymPy expressions for the nonzeros of every input, in order (``None``: symbols
        ``i{k}_{j}``).
    rename
        Maps the name of a called CasADi function to the SymPy function name; a function
        with several output nonzeros is asked once per output, as ``name[j]``.
    exact
        Turn floating-point constants into exact rationals.
    recognize_pi
        With ``exact``: write a constant that rounds to ``q pi`` or ``q / pi`` (``q`` a
        rational with denominator up to 360) as such, e.g. ``180 / pi`` for the degree
        conversion. ``False`` keeps the rational of the floating-point value, so that every
        constant is rational (exact ranks).
    unwrap_angles
        Replace ``atan2(sin(z), cos(z))`` by ``z``.

    Returns
    -------
    Conversion
        The outputs (dense SymPy matrices) and the registry of table functions.

    Raises
    ------
    NotImplementedError
        For an operation without a SymPy counterpart.
    """
    if not f.is_a("SXFunction"):
        f = f.expand()
    if args is None:
        args = [[sp.Symbol(f"i{k}_{j}", real=True) for j in range(f.nnz_in(k))]
                for k in range(f.n_in())]
    for k in range(f.n_in()):
        if len(args[k]) != f.nnz_in(k):
            raise ValueError(f"input {k} needs {f.nnz_in(k)} expressions, got {len(args[k])}")
    work: dict[int, sp.Expr] = {}
    # Work register -> ("sin" | "cos", argument) for the angle-wrap pattern; SymPy evaluates
    # sin(atan2(a, b)) eagerly, so the pattern is matched on the operations, not the result.
    trig: dict[int, tuple[str, sp.Expr]] = {}
    out_nz: list[dict[int, sp.Expr]] = [{} for _ in range(f.n_out())]
    tables: dict[str, TableFunction] = {}
    sx = None
    for k in range(f.n_instructions()):
        op = f.instruction_id(k)
        ins = f.instruction_input(k)
        outs = f.instruction_output(k)
        wrapped = None
        if op == ca.OP_ATAN2 and unwrap_angles:
            a, b = trig.get(ins[0]), trig.get(ins[1])
            if a is not None and b is not None and a[0] == "sin" and b[0] == "cos" \
                    and a[1] == b[1]:
                wrapped = a[1]
        if op != ca.OP_OUTPUT:
            for w in outs:
                trig.pop(w, None)
        if op == ca.OP_CONST:
            work[outs[0]] = _number(f.instruction_constant(k), exact, recognize_pi)
        elif op == ca.OP_INPUT:
            work[outs[0]] = sp.sympify(args[ins[0]][ins[1]])
        elif op == ca.OP_OUTPUT:
            out_nz[outs[0]][outs[1]] = work[ins[0]]
        elif op == ca.OP_ATAN2:
            work[outs[0]] = (wrapped if wrapped is not None
                             else sp.atan2(work[ins[0]], work[ins[1]]))
        elif op in _UNARY:
            arg = work[ins[0]]
            work[outs[0]] = _UNARY[op](arg)
            if op in (ca.OP_SIN, ca.OP_COS):
                trig[outs[0]] = ("sin" if op == ca.OP_SIN else "cos", arg)
        elif op in _BINARY:
            work[outs[0]] = _BINARY[op](work[ins[0]], work[ins[1]])
        elif op == ca.OP_CALL:
            sx = f.instructions_sx() if sx is None else sx
            g = sx[k].which_function()
            call_args = [work[i] for i in ins]
            n_out = len(outs)
            for j, w in enumerate(outs):
                if w < 0:
                    continue
                name = rename(g.name() if n_out == 1 else f"{g.name()}[{j}]")
                tables.setdefault(name, TableFunction(g, j, len(call_args)))
                work[w] = sp.Function(name, real=True)(*call_args)
        else:
            raise NotImplementedError(f"CasADi operation {op} has no SymPy counterpart")
    outputs = []
    for k in range(f.n_out()):
        s = f.sparsity_out(k)
        mat = sp.zeros(s.size1(), s.size2())
        rows, cols = s.get_triplet()
        for nz, (i, j) in enumerate(zip(rows, cols, strict=True)):
            mat[i, j] = out_nz[k].get(nz, sp.Integer(0))
        outputs.append(mat)
    return Conversion(outputs, tables)


def sx_to_sympy(expr: ca.SX, inputs: Sequence[ca.SX], symbols: Sequence[Sequence[sp.Expr]],
                **options: object) -> tuple[sp.Matrix, dict[str, TableFunction]]:
    """Convert one SX expression of the given SX inputs.

    Parameters
    ----------
    expr
        The expression (any shape).
    inputs
        The SX symbols it depends on; a dependence on any other symbol is an error.
    symbols
        SymPy expressions for the entries of each input.
    **options
        Passed to :func:`function_to_sympy`.

    Returns
    -------
    matrix, tables
        The SymPy matrix of ``expr`` and the table registry.
    """
    f = ca.Function("expr", list(inputs), [ca.densify(expr)])
    conv = function_to_sympy(f, symbols, **options)
    return conv.outputs[0], conv.tables


# ------------------------------------------------------------------ table evaluation
def _table_calls(expr: sp.Basic, tables: Mapping[str, TableFunction]
                 ) -> dict[sp.Basic, tuple[str, tuple[int, ...], tuple[sp.Expr, ...]]]:
    """Every application of a table (or of one of its derivatives) inside ``expr``.

    Returns a map from the SymPy sub-expression to ``(name, orders, arguments)``; the
    arguments of a matched node are searched as well (nested table calls).
    """
    found: dict[sp.Basic, tuple[str, tuple[int, ...], tuple[sp.Expr, ...]]] = {}

    def visit(node: sp.Basic) -> None:
        if node in found:
            return
        match = None
        if isinstance(node, sp.Subs) and isinstance(node.expr, sp.Derivative) \
                and node.expr.expr.func.__name__ in tables:
            der, app = node.expr, node.expr.expr
            mapping = dict(zip(node.variables, node.point, strict=True))
            point = tuple(mapping.get(a, a) for a in app.args)
            orders = tuple(sum(c for v, c in der.variable_count if v == a) for a in app.args)
            match = (app.func.__name__, orders, point)
        elif isinstance(node, sp.Derivative) and node.expr.func.__name__ in tables:
            app = node.expr
            orders = tuple(sum(c for v, c in node.variable_count if v == a) for a in app.args)
            match = (app.func.__name__, orders, tuple(app.args))
        elif isinstance(node, sp.core.function.AppliedUndef) and node.func.__name__ in tables:
            match = (node.func.__name__, (0,) * len(node.args), tuple(node.args))
        if match is not None:
            found[node] = match
            for a in match[2]:
                visit(a)
            return
        for a in node.args:
            visit(a)

    for item in (expr if isinstance(expr, sp.MatrixBase) else [expr]):
        visit(sp.sympify(item))
    return found


def _replace_calls(expr: sp.Basic, reps: Mapping[sp.Basic, sp.Basic]) -> sp.Basic:
    """Replace table calls in one simultaneous pass (outer matches take precedence)."""
    return expr.xreplace(dict(reps)) if reps else expr


def substitute_tables(expr: sp.Basic, tables: Mapping[str, TableFunction], *,
                      exact: bool = True, zero_tol: float = 0.0) -> sp.Basic:
    """Replace table values and derivatives at numeric arguments by their numeric values.

    Parameters
    ----------
    expr
        A SymPy expression or matrix.
    tables
        The registry of a :class:`Conversion`.
    exact
        Insert exact rationals of the floating-point values (``False``: SymPy floats).
    zero_tol
        Values with magnitude ``<= zero_tol`` are inserted as exact zeros.

    Returns
    -------
    sympy.Basic
        ``expr`` with every table call whose arguments are numbers evaluated.
    """
    out = expr
    while True:  # repeat for table calls nested in the arguments of others
        reps = {}
        for node, (name, orders, point) in _table_calls(out, tables).items():
            if not all(a.is_number for a in point):
                continue
            val = tables[name](*[float(a) for a in point], orders=orders)
            reps[node] = (sp.Integer(0) if abs(val) <= zero_tol
                          else _number(val, exact, recognize_pi=False))
        if not reps:
            return out
        out = _replace_calls(out, reps)


def lambdify_tables(args: Sequence[sp.Symbol], expr: sp.Basic,
                    tables: Mapping[str, TableFunction]) -> Callable[..., np.ndarray]:
    """A NumPy function of ``args`` for an expression that contains table calls.

    Every table application (value or derivative) is replaced by a fresh function backed by
    the CasADi table, so derivatives taken in SymPy can be evaluated numerically.

    Parameters
    ----------
    args
        The SymPy symbols of the function arguments.
    expr
        Expression or matrix.
    tables
        The registry of a :class:`Conversion`.

    Returns
    -------
    callable
        ``fn(*values)`` evaluating ``expr`` (scalar arguments).
    """
    calls = _table_calls(expr, tables)
    modules: dict[str, Callable[..., float]] = {}
    reps = {}
    for node, (name, orders, point) in calls.items():
        fname = f"{name}__d{'_'.join(str(o) for o in orders)}"
        tab = tables[name]

        def impl(*a: float, _tab: TableFunction = tab, _o: tuple[int, ...] = orders) -> float:
            return _tab(*a, orders=_o)

        modules[fname] = impl
        reps[node] = sp.Function(fname)(*point)
    return sp.lambdify(list(args), _replace_calls(expr, reps), modules=[modules, "numpy"])
