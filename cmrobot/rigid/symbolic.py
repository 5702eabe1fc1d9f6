"""Symbolic parameter values: run the Xacro model once and record what it computes.

A :class:`Tape` hands out one :class:`Symbol` per model parameter. Arithmetic on symbols
(``+ - * / ** ``, unary ``-``, ``abs``, comparisons) and the math functions of
:data:`FUNCTIONS` append a node to the tape instead of computing a number; ``str()`` of a
symbol is a token (:data:`TOKEN`) that ends up in the URDF text wherever the model prints
it. :meth:`Tape.evaluate` then replays the recorded operations on numbers -- the same
Python operators and ``math`` functions, in the same order, so the results are the very
floats Xacro would have printed for those parameters.

Anything that needs a concrete number from a symbol (``float()``, ``int()``, a condition,
a format specification, a function that is not traced) raises :class:`TraceError`: a
model whose *structure* depended on a parameter value cannot be replayed, and says so.
Write such a choice arithmetically (``(t > 0) * x`` instead of ``x if t > 0 else 0``).
"""

from __future__ import annotations

import math
import operator
import re
from collections.abc import Callable, Iterable, Mapping, Sequence

from cmrobot.errors import ModelError

__all__ = ["FUNCTIONS", "TOKEN", "Symbol", "Tape", "TraceError"]

#: How a symbol is printed into the URDF text (group 1: its node index on the tape).
TOKEN = re.compile(r"@@cmrobot_sym_(\d+)@@")


class TraceError(ModelError):
    """The model needed a concrete number from a parameter (the expression is named)."""


def _traced(name: str, function: Callable) -> Callable:
    def wrapper(*args):
        if any(isinstance(a, Symbol) for a in args):
            return _tape_of(args).record(function, name, args)
        return function(*args)

    wrapper.__name__ = name
    return wrapper


#: The ``math`` functions a traced model may apply to parameters (name -> traced function).
FUNCTIONS: dict[str, Callable] = {
    name: _traced(name, getattr(math, name))
    for name in ("radians", "degrees", "cos", "sin", "tan", "acos", "asin", "atan", "atan2", "sqrt", "hypot", "exp", "log")
}


def _tape_of(args: Iterable) -> Tape:
    tapes = {id(a.tape): a.tape for a in args if isinstance(a, Symbol)}
    if len(tapes) != 1:
        raise TraceError("symbols of two different traces were combined")
    return next(iter(tapes.values()))


class Symbol:
    """A value computed from the model parameters, recorded on a :class:`Tape`.

    Attributes:
        tape: The tape that holds the operation.
        index: The node index on the tape.
    """

    __slots__ = ("index", "tape")

    def __init__(self, tape: Tape, index: int) -> None:
        self.tape = tape
        self.index = index

    def _op(self, function: Callable, name: str, *args) -> Symbol:
        return self.tape.record(function, name, args)

    # arithmetic (left and right operands), as Python evaluates it
    def __add__(self, other): return self._op(operator.add, "+", self, other)
    def __radd__(self, other): return self._op(operator.add, "+", other, self)
    def __sub__(self, other): return self._op(operator.sub, "-", self, other)
    def __rsub__(self, other): return self._op(operator.sub, "-", other, self)
    def __mul__(self, other): return self._op(operator.mul, "*", self, other)
    def __rmul__(self, other): return self._op(operator.mul, "*", other, self)
    def __truediv__(self, other): return self._op(operator.truediv, "/", self, other)
    def __rtruediv__(self, other): return self._op(operator.truediv, "/", other, self)
    def __pow__(self, other): return self._op(operator.pow, "**", self, other)
    def __rpow__(self, other): return self._op(operator.pow, "**", other, self)
    def __neg__(self): return self._op(operator.neg, "neg", self)
    def __pos__(self): return self._op(operator.pos, "pos", self)
    def __abs__(self): return self._op(operator.abs, "abs", self)
    # comparisons give a symbolic 0/1 (use it arithmetically: (t > 0) * x)
    def __gt__(self, other): return self._op(operator.gt, ">", self, other)
    def __ge__(self, other): return self._op(operator.ge, ">=", self, other)
    def __lt__(self, other): return self._op(operator.lt, "<", self, other)
    def __le__(self, other): return self._op(operator.le, "<=", self, other)
    def __eq__(self, other): return self._op(operator.eq, "==", self, other)
    def __ne__(self, other): return self._op(operator.ne, "!=", self, other)

    def __hash__(self) -> int:
        return hash((id(self.tape), self.index))

    def __str__(self) -> str:
        return f"@@cmrobot_sym_{self.index}@@"

    __repr__ = __str__

    def __format__(self, spec: str) -> str:
        if spec:
            self._concrete(f"format(..., {spec!r})")
        return str(self)

    def _concrete(self, what: str):
        raise TraceError(
            f"the model needs a concrete number from the parameter expression {self.tape.describe(self.index)} "
            f"({what}): a model whose structure or text depends on a parameter value cannot be replayed; "
            "write the choice arithmetically (e.g. (t > 0) * x instead of x if t > 0 else 0) or make it a "
            f"configuration argument; traced functions are {', '.join(FUNCTIONS)}"
        )

    def __bool__(self): self._concrete("a condition")
    def __float__(self): self._concrete("float() or an untraced function")
    def __int__(self): self._concrete("int()")
    def __index__(self): self._concrete("an index")
    def __round__(self, ndigits=None): self._concrete("round()")
    def __trunc__(self): self._concrete("trunc()")
    def __floor__(self): self._concrete("floor()")
    def __ceil__(self): self._concrete("ceil()")
    def __complex__(self): self._concrete("complex()")


class Tape:
    """The operations recorded while the model ran with symbolic parameters.

    Args:
        parameters: Names of the parameters; :meth:`symbols` gives one symbol each.
    """

    def __init__(self, parameters: Sequence[str]) -> None:
        self.parameters = tuple(parameters)
        # node: (function, name, args); an arg is ("n", node index) or ("c", constant);
        # the first len(parameters) nodes are the parameters themselves (function None)
        self._nodes: list[tuple] = [(None, name, ()) for name in self.parameters]

    def symbols(self) -> dict[str, Symbol]:
        """Parameter name -> its symbol."""
        return {name: Symbol(self, i) for i, name in enumerate(self.parameters)}

    def __len__(self) -> int:
        return len(self._nodes)

    def record(self, function: Callable, name: str, args: Sequence) -> Symbol:
        """Append ``function(*args)`` (args: symbols of this tape or constants) and return its symbol."""
        encoded = []
        for a in args:
            if isinstance(a, Symbol):
                if a.tape is not self:
                    raise TraceError("symbols of two different traces were combined")
                encoded.append(("n", a.index))
            elif isinstance(a, (int, float)):
                encoded.append(("c", a))
            else:
                raise TraceError(f"parameter expression combined with a {type(a).__name__} ({a!r}) in {name!r}")
        self._nodes.append((function, name, tuple(encoded)))
        return Symbol(self, len(self._nodes) - 1)

    def describe(self, index: int, depth: int = 6) -> str:
        """A readable expression of node ``index`` (abridged below ``depth``)."""
        function, name, args = self._nodes[index]
        if function is None:
            return f"p[{name!r}]"
        if depth == 0:
            return "..."
        parts = [self.describe(v, depth - 1) if kind == "n" else repr(v) for kind, v in args]
        if name in FUNCTIONS or len(parts) == 1:
            return f"{name}({', '.join(parts)})"
        return f"({f' {name} '.join(parts)})"

    def program(self, outputs: Sequence[int]) -> Program:
        """The operations needed for nodes ``outputs``, ready to replay on numbers."""
        needed = set()
        stack = list(outputs)
        while stack:
            i = stack.pop()
            if i in needed:
                continue
            needed.add(i)
            stack.extend(v for kind, v in self._nodes[i][2] if kind == "n")
        order = sorted(needed)  # nodes are recorded after their arguments
        slot = {node: k for k, node in enumerate(order)}
        steps = []
        for node in order:
            function, name, args = self._nodes[node]
            if function is None:
                steps.append((None, name, ()))
            else:
                steps.append((function, name, tuple((kind == "n", slot[v] if kind == "n" else v) for kind, v in args)))
        return Program(tuple(steps), tuple(slot[i] for i in outputs))


#: Operators recorded by name, replayed with the same Python syntax.
_BINARY = {"+", "-", "*", "/", "**", ">", ">=", "<", "<=", "==", "!="}
_UNARY = {"neg": "-", "pos": "+"}


class Program:
    """A replayable list of operations (see :meth:`Tape.program`).

    The steps are turned once into one Python function of straight-line code (one
    assignment per step, the same operators and ``math`` functions, the constants bound
    by name, never printed), so that a replay costs a fraction of a millisecond. The code
    comes from the trace of the package's own model file, never from user input.

    Attributes:
        steps: ``(function, name, args)`` per operation; ``function`` None = a parameter.
        outputs: Step index of each requested output.
    """

    def __init__(self, steps: tuple, outputs: tuple[int, ...]) -> None:
        self.steps = steps
        self.outputs = outputs
        self._function = self._compile()

    @property
    def parameters(self) -> tuple[str, ...]:
        """The parameters the outputs depend on."""
        return tuple(name for function, name, _ in self.steps if function is None)

    def _compile(self) -> Callable[[Mapping[str, float]], list]:
        namespace: dict = {"__builtins__": {}, "abs": abs}
        lines = ["def replay(p):"]
        for k, (function, name, args) in enumerate(self.steps):
            if function is None:
                namespace[f"n{k}"] = name
                lines.append(f"    v{k} = p[n{k}]")
                continue
            operands = []
            for j, (is_node, v) in enumerate(args):
                if is_node:
                    operands.append(f"v{v}")
                else:
                    namespace[f"c{k}_{j}"] = v
                    operands.append(f"c{k}_{j}")
            if name in _BINARY:
                lines.append(f"    v{k} = {operands[0]} {name} {operands[1]}")
            elif name in _UNARY:
                lines.append(f"    v{k} = {_UNARY[name]}{operands[0]}")
            elif name == "abs":
                lines.append(f"    v{k} = abs({operands[0]})")
            else:
                namespace[f"f{k}"] = getattr(math, name)  # a traced math function, by its name
                lines.append(f"    v{k} = f{k}({', '.join(operands)})")
        lines.append(f"    return [{', '.join(f'v{i}' for i in self.outputs)}]")
        exec(compile("\n".join(lines), "<cmrobot replay>", "exec"), namespace)  # noqa: S102 - code of our own trace
        return namespace["replay"]

    def evaluate(self, params: Mapping[str, float]) -> list:
        """The outputs for numeric ``params`` (every name of :attr:`parameters` needed)."""
        return self._function(params)
