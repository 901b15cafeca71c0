"""Hardened XML reading and typed attribute access for case files.

The parser resolves no entities, loads no DTD, never touches the network and refuses huge trees;
any ``<!DOCTYPE>`` is rejected outright (that closes XXE and entity-expansion "billion laughs"
files). Input is capped at :data:`MAX_BYTES`.

Conventions of DualSPHysics' format honoured here: ``comment`` / ``units_comment`` attributes are
ignored, elements whose tag starts with ``_`` are commented out, ``active="false"`` disables an
element, and numeric attributes may be expressions (``#expr`` or a plain expression) over user
variables declared with ``<newvar NAME="expr"/>`` / ``<newvarcte NAME="expr"/>``.
"""

from __future__ import annotations

import ast
import math
import operator
import re
from collections.abc import Iterator, Mapping
from dataclasses import dataclass, field
from pathlib import Path

from lxml import etree

from xmlcase.errors import CaseError, nearest

#: Largest case file accepted (bytes). DualSPHysics cases are a few kB to a few hundred kB.
MAX_BYTES = 16 * 1024 * 1024

#: Attributes read nowhere and allowed everywhere: comments, ``active`` (handled by
#: :meth:`Reader.is_active`) and the names and hints GenCase ignores (``objname`` on every
#: DesignSPHysics command, ``cmt``, ``normallayers``)
IGNORED_ATTRS = frozenset({"comment", "units_comment", "active", "objname", "cmt",
                           "normallayers"})


def _parser() -> etree.XMLParser:
    return etree.XMLParser(
        resolve_entities=False,
        no_network=True,
        load_dtd=False,
        dtd_validation=False,
        huge_tree=False,
        remove_comments=True,
        remove_pis=True,
    )


def parse_bytes(data: bytes, file: str | Path) -> etree._Element:
    """Parse ``data`` safely and return the root element.

    Raises
    ------
    CaseError
        On oversized input, a DOCTYPE/entity declaration, or malformed XML.
    """
    if len(data) > MAX_BYTES:
        raise CaseError(
            f"file is {len(data)} bytes, larger than the {MAX_BYTES} byte limit for case files",
            file=file,
        )
    head = data[:4096].lower()
    if b"<!doctype" in data.lower() or b"<!entity" in head:
        line = data[: data.lower().find(b"<!doctype")].count(b"\n") + 1
        raise CaseError(
            "DOCTYPE/ENTITY declarations are not allowed in case files (DTDs and entities are "
            "never resolved, for safety)",
            file=file,
            line=line,
            expected="a plain XML document starting with <case>",
        )
    try:
        root = etree.fromstring(data, parser=_parser())
    except etree.XMLSyntaxError as exc:
        # GenCase's parser (TinyXML) reads a few things strict XML refuses: retry once with
        # those repaired; report the original error if the file is still malformed
        fixed, notes = repair_gencase_xml(data)
        root = None
        if notes:
            try:
                root = etree.fromstring(fixed, parser=_parser())
            except etree.XMLSyntaxError:
                root = None
        if root is None:
            line = exc.lineno if exc.lineno else None
            raise CaseError(f"malformed XML: {exc.msg}", file=file, line=line) from None
        root.set(REPAIRED_ATTR, "; ".join(notes))
    if root is None:
        raise CaseError("empty XML document", file=file)
    return root


#: Attribute set on the root of a file that needed :func:`repair_gencase_xml` (read by
#: :func:`xmlcase.case.load_case`, which turns it into a warning and removes it).
REPAIRED_ATTR = "_stepsph_repaired"

_XMLDECL = re.compile(rb"<\?xml\s[^>]*?\?>")
_COMMENT = re.compile(rb"<!--(.*?)-->", re.DOTALL)
_MARKUP = re.compile(
    rb"<!--.*?-->|<!\[CDATA\[.*?\]\]>|<\?.*?\?>"
    rb"|<[A-Za-z_][^<>\"']*(?:(?:\"[^\"]*\"|'[^']*')[^<>\"']*)*/?>",
    re.DOTALL,
)
_QUOTED = re.compile(rb"\"[^\"]*\"|'[^']*'")
_BARE_AMP = re.compile(rb"&(?!(?:[A-Za-z_][\w.-]*|#[0-9]+|#x[0-9A-Fa-f]+);)")


def repair_gencase_xml(data: bytes) -> tuple[bytes, list[str]]:
    """Repair what GenCase's XML parser reads but strict XML refuses; returns (bytes, notes).

    * an XML declaration after a comment (the header DesignSPHysics writes: ``<!-- Case name
      -->`` first): the declaration moves to the front;
    * ``--`` inside a comment (``<!---Phase 1 -->``): the comment's text is blanked (comments
      are dropped anyway), line breaks kept so error lines stay right;
    * a raw ``<`` or ``&`` in an attribute value (``if="ang<2 || ang>90"``): escaped.

    Nothing here resolves or admits entities or DTDs (the caller refuses ``<!DOCTYPE`` before).
    """
    notes = []
    out = data
    m = _XMLDECL.search(out)
    if m and out[: m.start()].strip(b" \t\r\n\xef\xbb\xbf"):
        decl = m.group(0)
        # keep the line count: the declaration's place becomes blank
        out = decl + out[: m.start()] + out[m.end():]
        notes.append("XML declaration after a comment moved to the front")

    def blank_comment(mc: re.Match) -> bytes:
        body = mc.group(1)
        if b"--" not in body and not body.endswith(b"-") and not body.startswith(b"-"):
            return mc.group(0)
        return b"<!--" + re.sub(rb"[^\n]", b" ", body) + b"-->"

    fixed = _COMMENT.sub(blank_comment, out)
    if fixed != out:
        notes.append("'--' inside a comment")
        out = fixed

    def escape_tag(mt: re.Match) -> bytes:
        tag = mt.group(0)
        if tag.startswith((b"<!", b"<?")):
            return tag
        return _QUOTED.sub(lambda q: _BARE_AMP.sub(b"&amp;", q.group(0)).replace(b"<", b"&lt;"),
                           tag)

    fixed = _MARKUP.sub(escape_tag, out)
    if fixed != out:
        notes.append("raw '<' or '&' in an attribute value escaped")
        out = fixed
    return out, notes


def parse_file(path: str | Path) -> etree._Element:
    """Read and safely parse the case file at ``path``."""
    path = Path(path)
    if not path.is_file():
        raise CaseError("case file not found", file=path)
    size = path.stat().st_size
    if size > MAX_BYTES:
        raise CaseError(
            f"file is {size} bytes, larger than the {MAX_BYTES} byte limit for case files",
            file=path,
        )
    if size == 0:
        raise CaseError("case file is empty", file=path, expected="an XML document <case>")
    return parse_bytes(path.read_bytes(), path)


# --------------------------------------------------------------------------------------------
# Expressions
# --------------------------------------------------------------------------------------------

_BINOPS = {
    ast.Add: operator.add,
    ast.Sub: operator.sub,
    ast.Mult: operator.mul,
    ast.Div: operator.truediv,
    ast.Pow: operator.pow,
    ast.Mod: operator.mod,
}
_UNOPS = {ast.UAdd: operator.pos, ast.USub: operator.neg}


def _wavelength(g: float, depth: float, period: float) -> float:
    """Linear-wave wavelength L from the dispersion relation
    ``L = g T^2 / (2 pi) tanh(2 pi d / L)`` (Dean & Dalrymple 1991, eq. 3.19), by fixed point."""
    length = g * period**2 / (2 * math.pi)
    for _ in range(200):
        length = g * period**2 / (2 * math.pi) * math.tanh(2 * math.pi * depth / length)
    return length


def _deg(f):
    return lambda x: f(math.radians(x))


def _adeg(f):
    return lambda *a: math.degrees(f(*a))


FUNCTIONS = {
    "sin": math.sin, "cos": math.cos, "tan": math.tan, "asin": math.asin, "acos": math.acos,
    "atan": math.atan, "atan2": math.atan2, "sqrt": math.sqrt, "exp": math.exp, "log": math.log,
    "log10": math.log10, "abs": abs, "pow": math.pow, "min": min, "max": max,
    "floor": math.floor, "ceil": math.ceil, "round": round, "sinh": math.sinh,
    "cosh": math.cosh, "tanh": math.tanh, "wavelength": _wavelength,
    # GenCase's: truncation, degree forms of the trigonometric functions
    "int": lambda x: float(math.trunc(x)), "sindg": _deg(math.sin), "cosdg": _deg(math.cos),
    "tandg": _deg(math.tan), "asindg": _adeg(math.asin), "acosdg": _adeg(math.acos),
    "atandg": _adeg(math.atan), "atan2dg": _adeg(math.atan2), "sqr": lambda x: x * x,
}
#: GenCase functions that need the case: ``eval(c, a, b)`` (a if c != 0 else b) and
#: ``roundposx/y/z(v)`` (v moved to the nearest lattice node along that axis)
SPECIAL_FUNCTIONS = ("eval", "roundposx", "roundposy", "roundposz")
CONSTANTS = {"pi": math.pi, "PI": math.pi, "e": math.e, "true": 1.0, "false": 0.0,
             "TRUE": 1.0, "FALSE": 0.0, "True": 1.0, "False": 0.0}
_CMPOPS = {ast.Lt: operator.lt, ast.LtE: operator.le, ast.Gt: operator.gt, ast.GtE: operator.ge,
           ast.Eq: operator.eq, ast.NotEq: operator.ne}
_LOGIC = re.compile(r"&&|\|\||!(?!=)")


def _roundpos(axis: str, value: float, variables: Mapping[str, float]) -> float:
    """GenCase's ``roundpos<axis>(v)``: the lattice coordinate nearest ``v`` along ``axis``
    (nodes at ``PosMin_<axis> + k Dp``)."""
    try:
        dp, origin = float(variables["Dp"]), float(variables[f"PosMin_{axis}"])
    except KeyError:
        raise ValueError(f"roundpos{axis}() needs Dp and PosMin_{axis}: use it inside "
                         "<geometry> after <definition>") from None
    return origin + math.floor((value - origin) / dp + 0.5) * dp


def evaluate(text: str, variables: Mapping[str, float]) -> float:
    """Evaluate a numeric expression (``+ - * / ^ **``, math functions, user variables).

    ``^`` is a power, as in DualSPHysics expressions. Only literals, variables, arithmetic and the
    whitelisted functions are allowed; anything else raises ``ValueError``.
    """
    src = text.strip()
    if src.startswith("#"):
        src = src[1:]
    if len(src) > 500:
        raise ValueError("expression longer than 500 characters")
    src = src.replace("^", "**")
    src = _LOGIC.sub(lambda m: {"&&": " and ", "||": " or "}.get(m.group(0), " not "),
                     src).strip()
    tree = ast.parse(src, mode="eval")

    def ev(node: ast.AST) -> float:
        if isinstance(node, ast.Expression):
            return ev(node.body)
        if isinstance(node, ast.Constant) and isinstance(node.value, (int, float)):
            if isinstance(node.value, bool):
                raise ValueError("booleans are not numbers")
            return float(node.value)
        if isinstance(node, ast.BinOp) and type(node.op) in _BINOPS:
            left, right = ev(node.left), ev(node.right)
            if isinstance(node.op, ast.Pow) and abs(right) > 1000:
                raise ValueError("exponent too large")
            return float(_BINOPS[type(node.op)](left, right))
        if isinstance(node, ast.UnaryOp) and type(node.op) in _UNOPS:
            return float(_UNOPS[type(node.op)](ev(node.operand)))
        if isinstance(node, ast.Name):
            if node.id in variables:
                return float(variables[node.id])
            if node.id in CONSTANTS:
                return CONSTANTS[node.id]
            hint = nearest(node.id, [*variables, *CONSTANTS])
            raise ValueError(
                f"unknown variable {node.id!r}" + (f" (did you mean {hint!r}?)" if hint else "")
            )
        if isinstance(node, ast.Compare) and all(type(o) in _CMPOPS for o in node.ops):
            left = ev(node.left)
            for op, comp in zip(node.ops, node.comparators, strict=True):
                right = ev(comp)
                if not _CMPOPS[type(op)](left, right):
                    return 0.0
                left = right
            return 1.0
        if isinstance(node, ast.BoolOp):
            vals = [ev(v) != 0 for v in node.values]
            return float(all(vals) if isinstance(node.op, ast.And) else any(vals))
        if isinstance(node, ast.UnaryOp) and isinstance(node.op, ast.Not):
            return float(ev(node.operand) == 0)
        if isinstance(node, ast.Call) and isinstance(node.func, ast.Name):
            name = node.func.id
            if node.keywords or (name not in FUNCTIONS and name not in SPECIAL_FUNCTIONS):
                raise ValueError(
                    f"unknown function {name!r}; supported: "
                    + ", ".join(sorted([*FUNCTIONS, *SPECIAL_FUNCTIONS])))
            if name == "eval":
                if len(node.args) != 3:
                    raise ValueError("eval(condition, if_true, if_false) takes 3 arguments")
                return ev(node.args[1]) if ev(node.args[0]) != 0 else ev(node.args[2])
            args = [ev(a) for a in node.args]
            if name.startswith("roundpos"):
                if len(args) != 1:
                    raise ValueError(f"{name}(value) takes 1 argument")
                return _roundpos(name[-1], args[0], variables)
            return float(FUNCTIONS[name](*args))
        what = type(node).__name__
        if isinstance(node, ast.Constant):
            what = f"literal {node.value!r}"
        elif isinstance(node, ast.Call):
            what = "call of a non-function"
        raise ValueError(f"unsupported expression element ({what})")

    return ev(tree)


# --------------------------------------------------------------------------------------------
# Element access
# --------------------------------------------------------------------------------------------


@dataclass
class Reader:
    """Typed access to the elements of one case file, with error locations and variables."""

    file: Path
    variables: dict[str, float] = field(default_factory=dict)
    external: frozenset[str] = frozenset()
    warnings: list[str] = field(default_factory=list)

    # -- errors ------------------------------------------------------------------------------
    def error(
        self,
        el: etree._Element | None,
        message: str,
        *,
        attr: str | None = None,
        expected: str | None = None,
        suggestion: str | None = None,
    ) -> CaseError:
        """Build a :class:`CaseError` located at ``el``."""
        element = None
        line = None
        if el is not None:
            element = str(el.tag)
            if el.tag == "parameter" and el.get("key"):
                element += f' key="{el.get("key")}"'
            line = el.sourceline
        return CaseError(
            message, file=self.file, line=line, element=element, expected=expected,
            suggestion=suggestion,
        )

    def warn(self, el: etree._Element | None, message: str) -> None:
        """Record a warning located at ``el``."""
        line = f":{el.sourceline}" if el is not None and el.sourceline else ""
        tag = f" <{el.tag}>" if el is not None else ""
        self.warnings.append(f"{self.file}{line}:{tag} {message}")

    # -- structure ---------------------------------------------------------------------------
    def is_active(self, el: etree._Element) -> bool:
        """False for ``_``-prefixed (commented-out) elements and ``active="false"``."""
        if not isinstance(el.tag, str) or el.tag.startswith("_"):
            return False
        active = el.get("active")
        if active is None:
            return True
        return self.parse_bool(el, "active", active)

    def children(
        self, el: etree._Element, allowed: Mapping[str, object] | set[str] | None = None
    ) -> Iterator[etree._Element]:
        """Active child elements; unknown tags (when ``allowed`` is given) are errors."""
        for child in el:
            if not isinstance(child.tag, str):
                continue
            if not self.is_active(child):
                continue
            if allowed is not None and child.tag not in allowed:
                raise self.error(
                    child,
                    f"unknown element inside <{el.tag}>",
                    expected="one of " + ", ".join(sorted(allowed)),
                    suggestion=nearest(child.tag, allowed),
                )
            yield child

    def child(
        self, el: etree._Element, tag: str, *, required: bool = False
    ) -> etree._Element | None:
        """The single active child ``tag`` of ``el`` (error if repeated or missing+required)."""
        found = [c for c in el if isinstance(c.tag, str) and c.tag == tag and self.is_active(c)]
        if len(found) > 1:
            raise self.error(found[1], f"<{tag}> given more than once inside <{el.tag}>")
        if not found:
            if required:
                raise self.error(el, f"missing required element <{tag}>", expected=f"<{tag}>")
            return None
        return found[0]

    def check_attrs(self, el: etree._Element, allowed: set[str] | frozenset[str]) -> None:
        """Reject attributes of ``el`` not in ``allowed`` (comment attributes are always fine)."""
        for name in el.attrib:
            if name in IGNORED_ATTRS or name.startswith("_"):
                continue
            if name not in allowed:
                raise self.error(
                    el,
                    f"unknown attribute {name!r}",
                    expected="attributes " + ", ".join(sorted(allowed)) if allowed else
                    "no attributes",
                    suggestion=nearest(name, allowed),
                )

    # -- values ------------------------------------------------------------------------------
    def parse_float(self, el: etree._Element, attr: str, text: str) -> float:
        """Parse a number or expression found in ``el``'s ``attr``."""
        raw = text.strip()
        try:
            value = float(raw)
        except ValueError:
            try:
                value = evaluate(raw, self.variables)
            except (ValueError, SyntaxError, TypeError, ZeroDivisionError, OverflowError,
                    RecursionError, MemoryError) as exc:
                raise self.error(
                    el,
                    f"{attr}={text!r} is not a number ({exc})",
                    attr=attr,
                    expected="a number or an expression over declared variables",
                ) from None
        if not math.isfinite(value):
            raise self.error(el, f"{attr}={text!r} is not finite", attr=attr,
                             expected="a finite number")
        return value

    def parse_bool(self, el: etree._Element, attr: str, text: str) -> bool:
        """Parse ``true/false/1/0`` (any case)."""
        low = text.strip().lower()
        if low in ("true", "1", "yes"):
            return True
        if low in ("false", "0", "no"):
            return False
        try:  # GenCase reads a number ("0.0") or an expression ("#freedraw") as a boolean
            return self.parse_float(el, attr, text) != 0
        except CaseError:
            pass
        raise self.error(el, f"{attr}={text!r} is not a boolean", attr=attr,
                         expected="true or false")

    def get_float(
        self,
        el: etree._Element,
        attr: str,
        default: float | None = None,
        *,
        required: bool = False,
        positive: bool = False,
        nonnegative: bool = False,
    ) -> float | None:
        """Float attribute with range checks; ``None``/``default`` when absent."""
        text = el.get(attr)
        if text is None:
            if required:
                raise self.error(el, f"missing required attribute {attr!r}", attr=attr,
                                 expected=f'{attr}="<number>"')
            return default
        value = self.parse_float(el, attr, text)
        if positive and value <= 0:
            raise self.error(el, f"{attr}={text!r} must be > 0", attr=attr,
                             expected="a positive number")
        if nonnegative and value < 0:
            raise self.error(el, f"{attr}={text!r} must be >= 0", attr=attr,
                             expected="a non-negative number")
        return value

    def get_int(
        self, el: etree._Element, attr: str, default: int | None = None, *,
        required: bool = False, minimum: int | None = None, maximum: int | None = None,
    ) -> int | None:
        """Integer attribute with range checks."""
        text = el.get(attr)
        if text is None:
            if required:
                raise self.error(el, f"missing required attribute {attr!r}", attr=attr,
                                 expected=f'{attr}="<integer>"')
            return default
        value = self.parse_float(el, attr, text)
        if value != int(value):
            raise self.error(el, f"{attr}={text!r} is not an integer", attr=attr,
                             expected="an integer")
        ivalue = int(value)
        if (minimum is not None and ivalue < minimum) or (maximum is not None and ivalue > maximum):
            lo = "" if minimum is None else str(minimum)
            hi = "" if maximum is None else str(maximum)
            raise self.error(el, f"{attr}={text!r} is out of range", attr=attr,
                             expected=f"an integer in [{lo}, {hi}]")
        return ivalue

    def get_bool(self, el: etree._Element, attr: str, default: bool = False) -> bool:
        """Boolean attribute."""
        text = el.get(attr)
        if text is None:
            return default
        return self.parse_bool(el, attr, text)

    def get_xyz(
        self, el: etree._Element, default: float | None = None, *, required: bool = True
    ) -> tuple[float, float, float]:
        """The ``x y z`` attributes of ``el`` as a 3-tuple."""
        out = []
        for a in ("x", "y", "z"):
            v = self.get_float(el, a, default, required=required and default is None)
            out.append(0.0 if v is None else v)
        return (out[0], out[1], out[2])

    # -- variables ---------------------------------------------------------------------------
    def define_variables(self, el: etree._Element) -> None:
        """Handle ``<newvar NAME="expr" .../>`` / ``<newvarcte>`` / ``<setvar>``."""
        for name, text in el.attrib.items():
            if name in IGNORED_ATTRS or name.startswith("_"):
                continue
            if not name.isidentifier():
                raise self.error(el, f"invalid variable name {name!r}", attr=name,
                                 expected="a name of letters, digits and _")
            if name in self.external:
                continue  # a value given from outside (gencase -evars:) wins
            self.variables[name] = self.parse_float(el, name, text)
