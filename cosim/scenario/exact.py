"""Which connections carry every value exactly, between FMI 2.0 and FMI 3.0 types.

A connection feeds an input of one type from an output of another only when every value of
the source type is a value of the destination type: an integer into a wider integer, an
integer into a float whose significand holds it (24 bits for Float32, 53 for Float64),
Float32 into Float64. Anything else (Float64 -> Float32, Int64 -> Float64, signed ->
unsigned, Boolean <-> numbers) is refused when the scenario is checked. FMI 2.0's Real,
Integer and Boolean are Float64, Int32 and Boolean here; an Enumeration is an Int32 (FMI 2.0's
fmi2Integer; an FMI 3.0 one is carried as an int32 too, its range checked when it is read).
"""

from __future__ import annotations

#: integer types: (lowest, highest) value
INT_RANGE = {"Int8": (-2**7, 2**7 - 1), "UInt8": (0, 2**8 - 1), "Int16": (-2**15, 2**15 - 1),
             "UInt16": (0, 2**16 - 1), "Int32": (-2**31, 2**31 - 1), "UInt32": (0, 2**32 - 1),
             "Int64": (-2**63, 2**63 - 1), "UInt64": (0, 2**64 - 1)}
#: floats: the integers they hold exactly, |n| <= 2^bits
FLOAT_INT_BITS = {"Float32": 24, "Float64": 53}
_FMI2 = {"Real": "Float64", "Integer": "Int32", "Boolean": "Boolean", "String": "String"}


def value_type(vi) -> str:
    """The FMI 3.0 name of a variable's value type (FMI 2.0 types mapped to theirs)."""
    t = vi.fmi_type or _FMI2.get(vi.type, vi.type)
    return "Int32" if t == "Enumeration" else t


def rounded(src: str, dst: str) -> bool:
    """Whether the named conversion ``rounded`` (to the nearest value of the destination, a
    float) applies: a float into a narrower float (Float64 -> Float32). Integers beyond a
    float's significand are not offered: the loops carry them as doubles exactly or refuse
    them where they are read."""
    return src in FLOAT_INT_BITS and dst == "Float32"


def exact(src: str, dst: str) -> bool:
    """Whether every value of type ``src`` is a value of type ``dst``."""
    if src == dst:
        return True
    if src == "Float32":
        return dst == "Float64"
    if src in INT_RANGE:
        lo, hi = INT_RANGE[src]
        if dst in INT_RANGE:
            dlo, dhi = INT_RANGE[dst]
            return dlo <= lo and hi <= dhi
        if dst in FLOAT_INT_BITS:
            return max(-lo, hi) <= 2**FLOAT_INT_BITS[dst]
    return False
