"""Source code of a polynomial transfer function: a C header and a Python function.

The generated code is built from checked identifiers only. Names read from a file
are data, never code:

* **free text** (the function's name, the units, term names) goes into C comments
  and the Python docstring through :func:`comment_text`, which keeps letters,
  digits, spaces and punctuation that can neither end a comment or a string nor
  splice lines (``*``, ``/``, ``\\``, ``?``, quotes and control characters become
  ``<U+hhhh>``);
* **identifiers** (inputs, outputs, the function) that are keywords or standard
  names of the target language (``int``, ``return``, ``NULL``, ``main``, ``True``,
  ``print``, C++ keywords, reserved ``_X``/``__x`` names), or that collide with
  a name the code already uses (a temporary such as ``p_a_2``, an output named like
  an input), get ``_`` appended until they are free: the same names always give
  the same code, and the header or docstring lists every renamed identifier.

Examples
--------
>>> comment_text("GPR */ int x; /*")
'GPR <U+002A><U+002F> int x; <U+002F><U+002A>'
>>> Namer(PYTHON_RESERVED).take("True")
'True_'
"""

from __future__ import annotations

import builtins
import keyword
import math
import re
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from typing import Protocol

import numpy as np
from numpy.typing import NDArray

from continuumlab.controllers.terms import TransferFunctionError

__all__ = [
    "CLAMPED_REGION",
    "CLAMPED_STROKE",
    "C_RESERVED",
    "EXPORT_RESERVED",
    "PYTHON_RESERVED",
    "ExportLimits",
    "Namer",
    "c_header",
    "comment_text",
    "python_source",
]

IDENTIFIER = re.compile(r"^[A-Za-z_][A-Za-z0-9_]*$")

#: Punctuation that can end neither a C comment nor a Python string, nor splice a line.
_SAFE_PUNCTUATION = set(" _-+.,:;()[]{}<>=#%^&|~!@$")

#: C (C89 to C23) and C++ keywords, and names the standard headers define as macros,
#: functions or types a user file around the header is likely to have included.
C_RESERVED = frozenset(
    """
    auto break case char const continue default do double else enum extern float for
    goto if inline int long register restrict return short signed sizeof static struct
    switch typedef union unsigned void volatile while _Alignas _Alignof _Atomic _Bool
    _Complex _Generic _Imaginary _Noreturn _Static_assert _Thread_local alignas alignof
    bool constexpr false nullptr static_assert thread_local true typeof typeof_unqual
    asm and and_eq bitand bitor catch char8_t char16_t char32_t class compl concept
    consteval constinit const_cast co_await co_return co_yield decltype delete
    dynamic_cast explicit export friend mutable namespace new noexcept not not_eq
    operator or or_eq private protected public reinterpret_cast requires
    static_cast template this throw try typeid typename using virtual wchar_t xor xor_eq
    main NULL EOF errno assert stdin stdout stderr offsetof va_arg va_list size_t
    ptrdiff_t FILE INFINITY NAN HUGE_VAL HUGE_VALF M_PI M_E float_t double_t
    complex imaginary I setjmp longjmp exit abort
    """.split()
)

#: Python keywords, soft keywords and builtins (``True``, ``print``, ``int``, ...).
PYTHON_RESERVED = frozenset([*keyword.kwlist, *keyword.softkwlist, *dir(builtins)])

#: Names neither export hands out: both languages' reserved names, so that the C header
#: and the Python function of one transfer function use the same identifiers.
EXPORT_RESERVED = C_RESERVED | PYTHON_RESERVED


class _Function(Protocol):
    """What code generation reads of a transfer function."""

    name: str
    inputs: tuple[str, ...]
    outputs: tuple[str, ...]
    units: tuple[str, str]
    terms: tuple[str, ...]
    degree: int
    exponents: NDArray[np.int64]
    coefficients: NDArray[np.float64]


#: The flags an exported function returns: the target was moved onto the valid region,
#: a length was clipped to the stroke.
CLAMPED_REGION = 1
CLAMPED_STROKE = 2

#: Local names of the clamp code (taken after every other identifier of the function).
CLAMP_LOCALS = ("flags", "region", "ax", "ay", "ex", "ey", "ee", "tol", "inside", "i",
                "s", "qx", "qy", "d", "best_x", "best_y", "best_d")  # fmt: skip


@dataclass(frozen=True)
class ExportLimits:
    """What an exported controller clamps, as the safety envelope does.

    Parameters
    ----------
    region : sequence of (alpha, beta), optional
        Corners (deg) of the valid region, a convex polygon in counter-clockwise
        order (the transfer function's ``reachable_hull_deg``). A target outside is
        moved to the nearest point of the region
        (:meth:`continuumlab.hardware.envelope.ValidRegion.clamp`'s rule).
    stroke_mm : float, optional
        Largest |L| per tendon, mm; a longer command is clipped to it.
    """

    region: tuple[tuple[float, float], ...] | None = None
    stroke_mm: float | None = None

    def __post_init__(self) -> None:
        if self.region is not None:
            corners = tuple((float(a), float(b)) for a, b in self.region)
            if len(corners) < 3 or not all(math.isfinite(v) for c in corners for v in c):
                raise TransferFunctionError(
                    "a valid region needs at least 3 finite corners (alpha, beta) in deg"
                )
            object.__setattr__(self, "region", corners)
        if self.stroke_mm is not None and not (
            math.isfinite(self.stroke_mm) and self.stroke_mm > 0
        ):
            raise TransferFunctionError(f"stroke_mm must be > 0, got {self.stroke_mm!r}")

    def edges(self) -> list[tuple[float, float, float, float, float, float]]:
        """Per edge: start (ax, ay), direction (ex, ey), squared length, inside tolerance."""
        assert self.region is not None
        v = self.region
        out = []
        for i, (ax, ay) in enumerate(v):
            bx, by = v[(i + 1) % len(v)]
            ex, ey = bx - ax, by - ay
            out.append((ax, ay, ex, ey, max(ex * ex + ey * ey, 1e-300),
                        1e-9 * math.hypot(ex, ey)))  # fmt: skip
        return out

    def describe(self) -> list[str]:
        """Comment lines saying what is clamped."""
        lines = []
        if self.region is not None:
            corners = ", ".join(f"({a:.6g}, {b:.6g})" for a, b in self.region)
            lines.append(f"Valid region (deg): targets outside the polygon {corners}")
            lines.append("are moved to its nearest point (flag 1).")
        if self.stroke_mm is not None:
            lines.append(f"Stroke: every |L| is clipped to {self.stroke_mm:g} mm (flag 2).")
        return [comment_text(x) for x in lines]


def _check_region_inputs(tf: _Function, limits: ExportLimits) -> None:
    if limits.region is not None and len(tf.inputs) != 2:
        raise TransferFunctionError(
            f"a valid region is a polygon in (alpha, beta); this function has "
            f"{len(tf.inputs)} inputs ({', '.join(tf.inputs)})"
        )


def _python_region(tf: _Function, names: _Names, limits: ExportLimits) -> list[str]:
    """Python statements that start the flags and clamp the target onto the region."""
    _check_region_inputs(tf, limits)
    n = names.local
    lines = [f"    {n['flags']} = 0"]
    if limits.region is None:
        return lines
    a, b = names.inputs
    rows = ", ".join("(" + ", ".join(repr(v) for v in e) + ")" for e in limits.edges())
    each = f"{n['ax']}, {n['ay']}, {n['ex']}, {n['ey']}, {n['ee']}, {n['tol']}"
    lines += [
        f"    {n['region']} = ({rows},)",
        f"    if any({n['ex']} * ({b} - {n['ay']}) - {n['ey']} * ({a} - {n['ax']}) < -{n['tol']}"
        f" for {each} in {n['region']}):",
        f"        {n['best_x']}, {n['best_y']}, {n['best_d']} = {a}, {b}, -1.0",
        f"        for {each} in {n['region']}:",
        f"            {n['s']} = (({a} - {n['ax']}) * {n['ex']} + ({b} - {n['ay']}) * {n['ey']})"
        f" / {n['ee']}",
        f"            {n['s']} = min(max({n['s']}, 0.0), 1.0)",
        f"            {n['qx']} = {n['ax']} + {n['s']} * {n['ex']}",
        f"            {n['qy']} = {n['ay']} + {n['s']} * {n['ey']}",
        f"            {n['d']} = ({a} - {n['qx']}) ** 2 + ({b} - {n['qy']}) ** 2",
        f"            if {n['best_d']} < 0.0 or {n['d']} < {n['best_d']}:",
        f"                {n['best_x']}, {n['best_y']}, {n['best_d']} = "
        f"{n['qx']}, {n['qy']}, {n['d']}",
        f"        {a}, {b} = {n['best_x']}, {n['best_y']}",
        f"        {n['flags']} |= 1",
    ]
    return lines


def _c_region(
    names: _Names,
    fn: str,
    ctype: str,
    literal: str,
    region: tuple[tuple[float, float], ...],
) -> list[str]:
    """A C function that moves (alpha, beta) onto the valid region; 1 if it moved them."""
    n = names.local
    a, b = names.inputs
    edges = ExportLimits(region).edges()
    m = len(edges)

    def table(k: int, name: str) -> str:
        values = ", ".join(c_number(e[k], literal) for e in edges)
        return f"    static const {ctype} {n[name]}[{m}] = {{{values}}};"

    zero, one = f"0.0{literal}", f"1.0{literal}"
    i = n["i"]
    return [
        f"static inline int {fn}({ctype} *{a}, {ctype} *{b})",
        "{",
        *(table(k, key) for k, key in enumerate(("ax", "ay", "ex", "ey", "ee", "tol"))),
        f"    int {i}, {n['inside']} = 1;",
        f"    {ctype} {n['best_x']} = *{a}, {n['best_y']} = *{b}, {n['best_d']} = -{one};",
        f"    for ({i} = 0; {i} < {m}; ++{i})",
        f"        if ({n['ex']}[{i}] * (*{b} - {n['ay']}[{i}]) - {n['ey']}[{i}] * "
        f"(*{a} - {n['ax']}[{i}]) < -{n['tol']}[{i}]) {n['inside']} = 0;",
        f"    if ({n['inside']}) return 0;",
        f"    for ({i} = 0; {i} < {m}; ++{i}) {{",
        f"        {ctype} {n['s']} = ((*{a} - {n['ax']}[{i}]) * {n['ex']}[{i}] + "
        f"(*{b} - {n['ay']}[{i}]) * {n['ey']}[{i}]) / {n['ee']}[{i}];",
        f"        {ctype} {n['qx']}, {n['qy']}, {n['d']};",
        f"        {n['s']} = {n['s']} < {zero} ? {zero} : ({n['s']} > {one} ? {one} : {n['s']});",
        f"        {n['qx']} = {n['ax']}[{i}] + {n['s']} * {n['ex']}[{i}];",
        f"        {n['qy']} = {n['ay']}[{i}] + {n['s']} * {n['ey']}[{i}];",
        f"        {n['d']} = (*{a} - {n['qx']}) * (*{a} - {n['qx']}) + "
        f"(*{b} - {n['qy']}) * (*{b} - {n['qy']});",
        f"        if ({n['best_d']} < {zero} || {n['d']} < {n['best_d']}) {{ {n['best_x']} = "
        f"{n['qx']}; {n['best_y']} = {n['qy']}; {n['best_d']} = {n['d']}; }}",
        "    }",
        f"    *{a} = {n['best_x']};",
        f"    *{b} = {n['best_y']};",
        "    return 1;",
        "}",
        "",
    ]


def comment_text(text: str) -> str:
    """``text`` safe inside a C comment, a C string and a Python docstring.

    ASCII letters, digits and harmless punctuation stay; every other character
    (``*``, ``/``, ``\\``, ``?`` — trigraphs —, quotes, newlines, non-ASCII)
    becomes ``<U+hhhh>``.
    """
    return "".join(
        ch if (ch.isascii() and ch.isalnum()) or ch in _SAFE_PUNCTUATION else f"<U+{ord(ch):04X}>"
        for ch in str(text)
    )


class Namer:
    """Hands out identifiers of one scope: never reserved, never twice.

    Parameters
    ----------
    reserved : iterable of str
        Names never handed out (the language's keywords and standard names).
    """

    def __init__(self, reserved: Iterable[str]) -> None:
        self.reserved = frozenset(reserved)
        self.taken: set[str] = set()

    def free(self, name: str) -> bool:
        """Whether ``name`` can be handed out now."""
        return (
            name not in self.taken
            and name not in self.reserved
            # reserved by the C standard (and Python's dunders): _X..., __x...
            and not re.match(r"^_[A-Z_]", name)
            and not name.endswith("_t")  # POSIX reserves type names ending in _t
        )

    def take(self, wanted: str) -> str:
        """``wanted``, or ``wanted`` with ``_`` appended until it is free; then taken."""
        if not IDENTIFIER.match(wanted):
            wanted = re.sub(r"[^A-Za-z0-9_]", "_", wanted) or "x"
            wanted = wanted if not wanted[0].isdigit() else f"x{wanted}"
        # a reserved prefix (_X..., __x...) stays reserved whatever is appended: prefix it
        name = f"x{wanted}" if re.match(r"^_[A-Z_]", wanted) else wanted
        while not self.free(name):
            name += "_"
        self.taken.add(name)
        return name


class _Names:
    """The identifiers of one generated function: inputs, outputs, temporaries."""

    def __init__(
        self,
        tf: _Function,
        reserved: frozenset[str],
        function: str,
        companions: Sequence[str] = (),
        locals_: Sequence[str] = (),
    ) -> None:
        self.namer = Namer(reserved)
        self.function = self.namer.take(function)
        # names derived from the function's (NAME_f, macros, the include guard) come
        # next: they are the header's interface, so inputs give way to them
        upper = self.function.upper()
        self.companions = [self.namer.take(c.format(self.function, upper)) for c in companions]
        self.out = self.namer.take("out")
        self.inputs = [self.namer.take(n) for n in tf.inputs]
        self.outputs = [self.namer.take(n) for n in tf.outputs]
        self.max_power = tf.exponents.max(axis=0) if len(tf.exponents) else None
        self.powers: dict[tuple[int, int], str] = {}
        for j, name in enumerate(tf.inputs):
            top = 0 if self.max_power is None else int(self.max_power[j])
            self.powers[(j, 1)] = self.inputs[j]
            for p in range(2, top + 1):
                self.powers[(j, p)] = self.namer.take(f"p_{name}_{p}")
        self.products = {
            k: self.namer.take(f"t_{k}")
            for k, exps in enumerate(tf.exponents)
            if np.count_nonzero(exps) > 1
        }
        #: the clamp's locals (region corners, flags, ...), after every other name
        self.local = {n: self.namer.take(n) for n in locals_}

    def renamed(self, tf: _Function, function: str, outputs: bool = True) -> list[str]:
        """``"old -> new"`` for every identifier the code spells differently
        (``outputs=False``: C, where outputs are slots of ``out``, not names)."""
        pairs = [(f"function {function}", self.function, function)]
        pairs += [(f"input {a}", b, a) for a, b in zip(tf.inputs, self.inputs, strict=True)]
        if outputs:
            pairs += [(f"output {a}", b, a) for a, b in zip(tf.outputs, self.outputs, strict=True)]
        return [f"{label} -> {new}" for label, new, old in pairs if new != old]


def _power_lines(
    tf: _Function, names: _Names, lang: str, ctype: str = "double"
) -> tuple[list[str], list[str]]:
    """Statements computing every power and every product term once, and each
    term's expression (empty for the constant): the outputs share them."""
    decl = f"const {ctype} " if lang == "c" else ""
    end = ";" if lang == "c" else ""
    lines = []
    for (j, p), name in names.powers.items():
        if p > 1:
            lines.append(f"{decl}{name} = {names.powers[(j, p - 1)]} * {names.inputs[j]}{end}")
    exprs = []
    for k, exps in enumerate(tf.exponents):
        factors = [names.powers[(j, int(p))] for j, p in enumerate(exps) if p]
        if k in names.products:
            lines.append(f"{decl}{names.products[k]} = {' * '.join(factors)}{end}")
            exprs.append(names.products[k])
        else:
            exprs.append(factors[0] if factors else "")
    return lines, exprs


def _function_name(default: str, function_name: str | None) -> str:
    if function_name is None:
        return default
    if not IDENTIFIER.match(function_name):
        raise TransferFunctionError(
            f"function name {function_name[:40]!r} is not an identifier ([A-Za-z_][A-Za-z0-9_]*)"
        )
    return function_name


def python_source(
    tf: _Function,
    default_name: str,
    function_name: str | None = None,
    limits: ExportLimits | None = None,
) -> str:
    """Source of a self-contained Python function (plain floats, no imports).

    ``def name(alpha, beta): ... return (L1, L2, L3)``; names that are Python
    keywords or builtins, or collide, are renamed (see the module notes) and the
    docstring lists them. With ``limits`` the target is first clamped onto the
    valid region and every length to the stroke, as the safety envelope does, and
    the function returns ``((L1, L2, L3), flags)``: flags 0 (nothing clamped),
    ``CLAMPED_REGION`` (1) and/or ``CLAMPED_STROKE`` (2).
    """
    wanted = _function_name(default_name, function_name)
    names = _Names(tf, EXPORT_RESERVED, wanted, locals_=CLAMP_LOCALS if limits else ())
    lines, exprs = _power_lines(tf, names, "py")
    body = _python_region(tf, names, limits) if limits else []
    body += [f"    {line}" for line in lines]
    for out, row in zip(names.outputs, tf.coefficients, strict=True):
        terms = [
            repr(float(c)) if not e else f"{float(c)!r} * {e}"
            for c, e in zip(row, exprs, strict=True)
        ]
        body.append(f"    {out} = " + " + ".join(terms or ["0.0"]))
    doc = [
        f"    {comment_text(tf.name)}: ({', '.join(tf.inputs)}) [{comment_text(tf.units[0])}]"
        f" -> ({', '.join(tf.outputs)}) [{comment_text(tf.units[1])}];"
        f" static map, degree {tf.degree}.",
    ]
    renamed = names.renamed(tf, wanted)
    if renamed:
        doc.append("")
        doc.append("    Renamed identifiers: " + "; ".join(renamed) + ".")
    result = f"({', '.join(names.outputs)},)"
    if limits is not None:
        doc += ["", *(f"    {line}" for line in limits.describe())]
        flags = names.local["flags"]
        if limits.stroke_mm is not None:
            s = repr(float(limits.stroke_mm))
            for out in names.outputs:
                body += [
                    f"    if {out} > {s} or {out} < -{s}:",
                    f"        {out} = {s} if {out} > 0 else -{s}",
                    f"        {flags} |= 2",
                ]
        result = f"{result}, {flags}"
    return (
        f"def {names.function}({', '.join(names.inputs)}):\n"
        f'    """{doc[0].strip()}'
        + "".join(f"\n{line}" if line else "\n" for line in doc[1:])
        + '\n    """\n'
        + "\n".join(body)
        + f"\n    return {result}\n"
    )


def c_header(
    tf: _Function,
    default_name: str,
    function_name: str | None = None,
    limits: ExportLimits | None = None,
) -> str:
    """A self-contained C header: one ``static inline`` function in double, one in float.

    ``int NAME(double alpha, double beta, double out[3])`` and ``NAME_f`` with
    floats; no allocation, no library calls, powers by multiplication. Compiles
    with ``gcc -Wall -Wextra -Werror -Wdouble-promotion`` (C99 or later; C++ too).
    Double literals have 17 significant digits (the same double back); the float
    function's literals carry ``f``, so it computes in float throughout.

    The return value is 0, or the flags of what was clamped: with ``limits`` the
    target is first moved onto the valid region (``NAME_CLAMPED_REGION``, 1) and
    every length clipped to the stroke (``NAME_CLAMPED_STROKE``, 2), as the
    safety envelope does; without, it is always 0.
    """
    wanted = _function_name(default_name, function_name)
    # one scope for the whole header: the float function, macros and guard too
    companions = ("{0}_f", "CONTINUUMLAB_{1}_H", "{1}_N_INPUTS", "{1}_N_OUTPUTS",
                  "{0}_region", "{0}_region_f", "{1}_CLAMPED_REGION",
                  "{1}_CLAMPED_STROKE")  # fmt: skip
    names = _Names(tf, EXPORT_RESERVED, wanted, companions,
                   locals_=CLAMP_LOCALS if limits else ())  # fmt: skip
    fname = names.function
    f_name, guard, n_inputs, n_outputs, region_fn, region_f, m_region, m_stroke = names.companions
    n_out = len(tf.outputs)
    outputs = ", ".join(f"out[{k}] {o}" for k, o in enumerate(tf.outputs))
    text = [
        f"/* {comment_text(tf.name)}: static polynomial map (not a Laplace-domain "
        "transfer function).",
        f" * inputs  {', '.join(tf.inputs)} [{comment_text(tf.units[0])}]",
        f" * outputs {outputs} [{comment_text(tf.units[1])}]",
        f" * degree {tf.degree}, {len(tf.terms)} terms: "
        + comment_text(", ".join(tf.terms)).replace("<U+002A>", " "),
    ]
    renamed = names.renamed(tf, wanted, outputs=False)
    if renamed:
        text.append(" * renamed identifiers: " + "; ".join(renamed))
    text += [
        " * Generated by continuumlab; no allocation, no dependencies. */",
        f"#ifndef {guard}",
        f"#define {guard}",
        "",
        f"#define {n_inputs} {len(tf.inputs)}",
        f"#define {n_outputs} {n_out}",
        f"#define {m_region} 1",
        f"#define {m_stroke} 2",
        "",
    ]
    if limits is not None:
        text += [f"/* {line} */" for line in limits.describe()] + [""]
    for ctype, name, literal, region in (("double", fname, "", region_fn),
                                         ("float", f_name, "f", region_f)):  # fmt: skip
        args = ", ".join(f"{ctype} {n}" for n in names.inputs)
        lines, exprs = _power_lines(tf, names, "c", ctype)
        flags = names.local.get("flags", "")
        if limits is not None and limits.region is not None:
            _check_region_inputs(tf, limits)
            text += _c_region(names, region, ctype, literal, limits.region)
        text.append(f"static inline int {name}({args}, {ctype} {names.out}[{n_out}])")
        text.append("{")
        if limits is not None:
            pointers = ", ".join(f"&{n}" for n in names.inputs)
            start = f"{region}({pointers})" if limits.region is not None else "0"
            text.append(f"    int {flags} = {start};")
        text += [f"    {line}" for line in lines]
        for k, row in enumerate(tf.coefficients):
            terms = [
                c_number(c, literal) if not e else f"{c_number(c, literal)} * {e}"
                for c, e in zip(row, exprs, strict=True)
            ]
            text.append(f"    {names.out}[{k}] = " + " + ".join(terms or [f"0.0{literal}"]) + ";")
        if limits is not None and limits.stroke_mm is not None:
            lim = c_number(limits.stroke_mm, literal)
            for k in range(n_out):
                o = f"{names.out}[{k}]"
                text.append(f"    if ({o} > {lim}) {{ {o} = {lim}; {flags} |= {m_stroke}; }}")
                text.append(
                    f"    else if ({o} < -{lim}) {{ {o} = -{lim}; {flags} |= {m_stroke}; }}"
                )
        powers = names.max_power
        unused = [n for j, n in enumerate(names.inputs) if powers is None or not powers[j]]
        text += [f"    (void){n};" for n in unused]
        text.append(f"    return {flags or '0'};")
        text.append("}")
        text.append("")
    text.append(f"#endif /* {guard} */")
    return "\n".join(text) + "\n"


def c_number(c: float, literal: str = "") -> str:
    """A C literal of ``c``: 17 significant digits, the exact same double read back.

    ``literal`` is the suffix (``"f"`` for float). Negative numbers are
    parenthesised so that ``x * -1.5`` never reads as ``x *- 1.5``.
    """
    text = f"{float(c):.17g}"
    if not any(ch in text for ch in ".e"):
        text += ".0"
    return f"({text}{literal})" if text.startswith("-") else f"{text}{literal}"


def unique_stems(stems: Sequence[str]) -> list[str]:
    """File stems made distinct, in order: a repeat gets ``_2``, ``_3``, ...

    Compared without case, so ``GPR.h`` and ``gpr.h`` never overwrite each other
    on a case-insensitive file system.
    """
    seen: set[str] = set()
    out = []
    for stem in stems:
        name, k = stem, 2
        while name.lower() in seen:
            name, k = f"{stem}_{k}", k + 1
        seen.add(name.lower())
        out.append(name)
    return out
