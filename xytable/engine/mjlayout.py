"""Where the fields the per-step callbacks touch sit inside MuJoCo's C structs.

The callbacks receive raw ``mjModel*`` and ``mjData*`` pointers.  The byte
offsets of the fields they use are worked out once per process from the
declaration in ``mujoco.introspect`` and checked against known values in the
structs' memory, so a MuJoCo release that moves a field is detected instead
of read wrongly.
"""

from __future__ import annotations

import ctypes
import functools
import math
from dataclasses import dataclass

import mujoco
from mujoco.introspect import structs

POINTER_FIELDS = ("qpos", "qvel", "ctrl", "userdata", "qfrc_passive")  # in mjData's declaration order, after time
_TIME_MARK = 1234.5678125  # exactly representable, and no time a fresh MjData holds
_NUSERDATA_MARKS = (7919, 104729)  # two primes no other size field of the probe models equals
_MAX_SCAN_BYTES = 1 << 20
_MODEL_SCAN_BYTES = 4096  # the size fields lead mjModel, which is far larger


class LayoutError(RuntimeError):
    """The struct layout of this MuJoCo could not be established."""


@dataclass(frozen=True)
class StructLayout:
    """Byte offsets: ``time`` and the array pointers in mjData, ``nuserdata`` in mjModel."""

    time: int
    qpos: int
    qvel: int
    ctrl: int
    userdata: int
    qfrc_passive: int
    nuserdata: int


def _probe_model(nuserdata: int) -> mujoco.MjModel:
    return mujoco.MjModel.from_xml_string(
        f'<mujoco><size nuserdata="{nuserdata}"/><worldbody><body><joint name="j" type="slide"/>'
        '<geom size=".1"/></body></worldbody><actuator><motor joint="j"/></actuator></mujoco>'
    )


def _word(address: int) -> int:
    return ctypes.c_uint64.from_address(address).value


def _offsets_after_time(time_offset: int) -> dict[str, int]:
    """Offsets of the fields after ``time`` in mjData, summed from MuJoCo's declaration.

    From ``time`` to ``qfrc_passive`` the struct holds only mjtNum values and
    pointers, all 8 bytes and 8-aligned; anything else means the declaration
    changed, and is refused.
    """
    fields = structs.STRUCTS["mjData"].fields
    names = [f.name for f in fields]
    out, off = {}, time_offset
    for f in fields[names.index("time") : names.index(POINTER_FIELDS[-1]) + 1]:
        kind = type(f.type).__name__
        if kind == "PointerType" or (kind == "ValueType" and f.type.name == "mjtNum"):
            size = 8
        elif kind == "ArrayType" and getattr(f.type.inner_type, "name", "") == "mjtNum":
            size = 8 * int(math.prod(f.type.extents))
        else:
            raise LayoutError(f"mjData.{f.name} is a {f.type}, not a number or pointer, in MuJoCo {mujoco.__version__}")
        out[f.name] = off
        off += size
    return out


@functools.cache
def struct_layout() -> StructLayout:
    """The offsets for the running MuJoCo; raises :class:`LayoutError` if they cannot be found."""
    model_a, model_b = (_probe_model(n) for n in _NUSERDATA_MARKS)
    data = mujoco.MjData(model_a)
    data.time = _TIME_MARK
    time_bits = ctypes.c_uint64.from_buffer(ctypes.c_double(_TIME_MARK)).value
    base = data._address
    # time is the first field looked for; the scan stops there, inside the struct.
    for time_offset in range(0, _MAX_SCAN_BYTES, 8):
        if _word(base + time_offset) == time_bits:
            break
    else:
        raise LayoutError(f"cannot find mjData.time in MuJoCo {mujoco.__version__}")
    declared = _offsets_after_time(time_offset)
    found = {"time": time_offset}
    for name in POINTER_FIELDS:
        off = declared[name]
        if _word(base + off) != getattr(data, name).ctypes.data:
            raise LayoutError(f"mjData.{name} is not where MuJoCo {mujoco.__version__} declares it")
        found[name] = off
    a, b = model_a._address, model_b._address
    hits = [
        off
        for off in range(0, _MODEL_SCAN_BYTES, 8)
        if _word(a + off) == _NUSERDATA_MARKS[0] and _word(b + off) == _NUSERDATA_MARKS[1]
    ]
    if len(hits) != 1:
        raise LayoutError(f"cannot find mjModel.nuserdata in MuJoCo {mujoco.__version__}")
    return StructLayout(nuserdata=hits[0], **found)
