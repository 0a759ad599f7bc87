"""Integer tables of generated C stored packed, unpacked once when the library loads.

CasADi writes every sparsity pattern and index map of a generated function as a
``static const casadi_int`` array in decimal. Of an OCP's, most grow with the horizon:
qrqp's KKT and QR fill patterns, HPIPM's block maps, the stage blocks' index maps
(1.41 MB of the 2.15 MB of the five-link's generated sqp at N = 100, against 125 kB at
N = 10). They are periodic in the stage: the differences of successive entries repeat
with the stage's period, up to the horizon's two ends. So each large table is written
as its differences, with every stretch of differences that occurred before replaced by
a copy of it (LZ77 on the differences, copies may overlap their source), and unpacked
into a writable array of the same name by a constructor that runs when the library is
loaded (before any of its functions can be called). The code that reads the tables is
unchanged; what stays O(N) is the memory they are unpacked into, not the source.

Token stream: ``0, c, d_1 .. d_c`` is c literal differences; ``dist, length`` (dist > 0)
copies ``length`` differences starting ``dist`` back. The first difference is the first
entry itself. Every packed table is unpacked in Python and compared with the original
before it replaces it.
"""

from __future__ import annotations

import re

__all__ = ["pack_tables", "pack", "unpack"]

_TABLE = re.compile(r"static const casadi_int (casadi_s\d+)\[(\d+)\] =\s*\{([^}]*)\};")
_KEY = 4  # differences hashed to find earlier occurrences
_MIN_COPY = 8  # a copy costs two tokens: shorter repeats stay literal
_CANDIDATES = 8  # the latest earlier occurrences tried per position
_MIN_VALUES = 256  # smaller tables are not worth a packed copy and a call

_UNPACK_C = r"""
/* tables stored packed (see the tables' tokens above); unpacked at load */
static void fl_unpack(const casadi_int* tok, casadi_int n_tok, casadi_int* out) {
  casadi_int i = 0, k = 0, j, c, dist, sum = 0;
  while (i < n_tok) {
    if (tok[i] == 0) {
      c = tok[i + 1];
      for (j = 0; j < c; ++j) out[k++] = tok[i + 2 + j];
      i += 2 + c;
    } else {
      dist = tok[i];
      c = tok[i + 1];
      for (j = 0; j < c; ++j, ++k) out[k] = out[k - dist];
      i += 2;
    }
  }
  for (j = 0; j < k; ++j) out[j] = (sum += out[j]);
}
__attribute__((constructor)) static void fl_unpack_tables(void) {
"""


def _differences(values: list[int]) -> list[int]:
    return values[:1] + [b - a for a, b in zip(values, values[1:])]


def pack(values: list[int]) -> list[int]:
    """The token stream of ``values`` (see the module's docstring)."""
    d = _differences(values)
    n = len(d)
    seen: dict[tuple, list[int]] = {}
    tokens: list[int] = []
    literal: list[int] = []

    def note(i: int) -> None:
        if i + _KEY <= n:
            seen.setdefault(tuple(d[i : i + _KEY]), []).append(i)

    i = 0
    while i < n:
        length, dist = 0, 0
        for j in seen.get(tuple(d[i : i + _KEY]), [])[-_CANDIDATES:]:
            m = 0
            while i + m < n and d[j + m] == d[i + m]:
                m += 1
            if m > length:
                length, dist = m, i - j
        if length >= _MIN_COPY:
            if literal:
                tokens += [0, len(literal), *literal]
                literal = []
            tokens += [dist, length]
            for t in range(i, i + length):
                note(t)
            i += length
        else:
            literal.append(d[i])
            note(i)
            i += 1
    if literal:
        tokens += [0, len(literal), *literal]
    return tokens


def unpack(tokens: list[int]) -> list[int]:
    """The values of a token stream: what the generated ``fl_unpack`` computes."""
    d: list[int] = []
    i = 0
    while i < len(tokens):
        if tokens[i] == 0:
            c = tokens[i + 1]
            d += tokens[i + 2 : i + 2 + c]
            i += 2 + c
        else:
            dist, c = tokens[i], tokens[i + 1]
            for _ in range(c):
                d.append(d[-dist])
            i += 2
    out, total = [], 0
    for x in d:
        total += x
        out.append(total)
    return out


def _c_array(values: list[int]) -> str:
    rows = (", ".join(map(str, values[k : k + 16])) for k in range(0, len(values), 16))
    return "{" + ",\n  ".join(rows) + "}"


def pack_tables(source: str, min_values: int = _MIN_VALUES) -> str:
    """``source`` with each integer table of at least ``min_values`` entries that packs
    smaller stored packed, and the constructor that unpacks them. Unchanged when none
    does."""
    calls: list[str] = []

    def replace(match: re.Match) -> str:
        name, size = match.group(1), int(match.group(2))
        if size < min_values:
            return match.group(0)
        values = [int(v) for v in match.group(3).replace("\n", " ").split(",") if v.strip()]
        if len(values) != size:  # a declaration this parser does not read as CasADi's
            return match.group(0)
        tokens = pack(values)
        packed = _c_array(tokens)
        if len(packed) >= len(match.group(0)) or unpack(tokens) != values:
            return match.group(0)
        calls.append(f"  fl_unpack({name}_packed, {len(tokens)}, {name});\n")
        return (
            f"static const casadi_int {name}_packed[{len(tokens)}] = {packed};\n"
            f"static casadi_int {name}[{size}];"
        )

    packed_source = _TABLE.sub(replace, source)
    if not calls:
        return source
    return packed_source + _UNPACK_C + "".join(calls) + "}\n"
