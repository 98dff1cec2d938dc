"""Calling Chipmunk (pymunk's C library) from numba-compiled code.

The physics world runs a whole decision (every control period of both robots and
every physics step) in one numba call, so the per-step work stays out of Python.
The kernel reaches Chipmunk through the addresses of its C functions, which
pymunk's cffi module exposes, and through the small numba intrinsics below that
call such an address with the C signature. ``cpVect`` (two doubles) is passed and
returned by value, which the x86-64 System V and AArch64 calling conventions do
in two floating-point registers, as LLVM lowers a ``{double, double}`` value.
Other platforms (Windows passes such a struct through memory) use the Python
loop of the kernel instead (:data:`AVAILABLE` is False there).

Handles are plain integers: the address of a ``cpSpace`` or ``cpBody``
(:func:`handle`); they are valid as long as the pymunk object lives.
"""

from __future__ import annotations

import platform
import sys
from typing import Any

import pymunk
from llvmlite import ir
from numba import types
from numba.core import cgutils
from numba.extending import intrinsic
from pymunk._chipmunk import ffi, lib

#: Whether Chipmunk can be called from numba on this platform (not on Windows; x86-64 and arm64).
AVAILABLE = sys.platform != "win32" and platform.machine().lower() in (
    "x86_64",
    "amd64",
    "aarch64",
    "arm64",
)

_I8P = ir.IntType(8).as_pointer()
_D = ir.DoubleType()
_VEC = ir.LiteralStructType([_D, _D])


def _address(name: str) -> int:
    return int(ffi.cast("uintptr_t", ffi.addressof(lib, name)))


def handle(obj: Any) -> int:
    """The C address behind a pymunk ``Space`` or ``Body``."""
    cdata = obj._space if isinstance(obj, pymunk.Space) else obj._body
    return int(ffi.cast("uintptr_t", cdata))


SPACE_STEP = _address("cpSpaceStep")
BODY_GET_POSITION = _address("cpBodyGetPosition")
BODY_GET_ANGLE = _address("cpBodyGetAngle")
BODY_GET_VELOCITY = _address("cpBodyGetVelocity")
BODY_SET_VELOCITY = _address("cpBodySetVelocity")
BODY_SET_ANGULAR_VELOCITY = _address("cpBodySetAngularVelocity")
SHAPE_SEGMENT_QUERY = _address("cpShapeSegmentQuery")
BODY_GET_ANGULAR_VELOCITY = _address("cpBodyGetAngularVelocity")


def shape_handle(shape: Any) -> int:
    """The C address behind a pymunk ``Shape``."""
    return int(ffi.cast("uintptr_t", shape._shape))


def _call_get_vec(typingctx: Any, fn: Any, obj: Any) -> Any:
    """``cpVect fn(void *obj)`` -> (x, y)."""
    sig = types.UniTuple(types.float64, 2)(types.uintp, types.uintp)

    def codegen(context: Any, builder: Any, signature: Any, args: Any) -> Any:
        f = builder.inttoptr(args[0], ir.FunctionType(_VEC, [_I8P]).as_pointer())
        res = builder.call(f, [builder.inttoptr(args[1], _I8P)])
        parts = [builder.extract_value(res, 0), builder.extract_value(res, 1)]
        return context.make_tuple(builder, signature.return_type, parts)

    return sig, codegen


call_get_vec: Any = intrinsic(_call_get_vec)


def _call_set_vec(typingctx: Any, fn: Any, obj: Any, x: Any, y: Any) -> Any:
    """``void fn(void *obj, cpVect v)`` with ``v = (x, y)``."""
    sig = types.void(types.uintp, types.uintp, types.float64, types.float64)

    def codegen(context: Any, builder: Any, signature: Any, args: Any) -> Any:
        f = builder.inttoptr(args[0], ir.FunctionType(ir.VoidType(), [_I8P, _VEC]).as_pointer())
        v = ir.Constant(_VEC, ir.Undefined)
        v = builder.insert_value(builder.insert_value(v, args[2], 0), args[3], 1)
        builder.call(f, [builder.inttoptr(args[1], _I8P), v])
        return context.get_dummy_value()

    return sig, codegen


call_set_vec: Any = intrinsic(_call_set_vec)


def _call_get_double(typingctx: Any, fn: Any, obj: Any) -> Any:
    """``double fn(void *obj)``."""
    sig = types.float64(types.uintp, types.uintp)

    def codegen(context: Any, builder: Any, signature: Any, args: Any) -> Any:
        f = builder.inttoptr(args[0], ir.FunctionType(_D, [_I8P]).as_pointer())
        return builder.call(f, [builder.inttoptr(args[1], _I8P)])

    return sig, codegen


call_get_double: Any = intrinsic(_call_get_double)


def _call_set_double(typingctx: Any, fn: Any, obj: Any, x: Any) -> Any:
    """``void fn(void *obj, double x)``."""
    sig = types.void(types.uintp, types.uintp, types.float64)

    def codegen(context: Any, builder: Any, signature: Any, args: Any) -> Any:
        f = builder.inttoptr(args[0], ir.FunctionType(ir.VoidType(), [_I8P, _D]).as_pointer())
        builder.call(f, [builder.inttoptr(args[1], _I8P), args[2]])
        return context.get_dummy_value()

    return sig, codegen


call_set_double: Any = intrinsic(_call_set_double)


def _call_segment_query(
    typingctx: Any, fn: Any, shape: Any, ax: Any, ay: Any, bx: Any, by: Any, radius: Any
) -> Any:
    """``cpBool cpShapeSegmentQuery(shape, cpVect a, cpVect b, double radius, NULL)``:
    whether the segment a -> b (swept by ``radius``) touches the shape."""
    sig = types.boolean(
        types.uintp, types.uintp, types.float64, types.float64, types.float64, types.float64,
        types.float64,
    )  # fmt: skip

    def codegen(context: Any, builder: Any, signature: Any, args: Any) -> Any:
        i8 = ir.IntType(8)
        f = builder.inttoptr(
            args[0], ir.FunctionType(i8, [_I8P, _VEC, _VEC, _D, _I8P]).as_pointer()
        )
        a = ir.Constant(_VEC, ir.Undefined)
        a = builder.insert_value(builder.insert_value(a, args[2], 0), args[3], 1)
        b = ir.Constant(_VEC, ir.Undefined)
        b = builder.insert_value(builder.insert_value(b, args[4], 0), args[5], 1)
        res = builder.call(
            f, [builder.inttoptr(args[1], _I8P), a, b, args[6], ir.Constant(_I8P, None)]
        )
        return builder.icmp_unsigned("!=", res, ir.Constant(i8, 0))

    return sig, codegen


call_segment_query: Any = intrinsic(_call_segment_query)


_QUERY_INFO = ir.LiteralStructType([_I8P, _VEC, _VEC, _D])  # cpSegmentQueryInfo


def _call_segment_alpha(
    typingctx: Any, fn: Any, shape: Any, ax: Any, ay: Any, bx: Any, by: Any, radius: Any
) -> Any:
    """``cpShapeSegmentQuery(shape, a, b, radius, &info)``: the fraction ``info.alpha``
    (0..1) of the way from a to b where the segment first touches the shape, or 2.0
    when it does not touch it."""
    sig = types.float64(
        types.uintp, types.uintp, types.float64, types.float64, types.float64, types.float64,
        types.float64,
    )  # fmt: skip

    def codegen(context: Any, builder: Any, signature: Any, args: Any) -> Any:
        i8 = ir.IntType(8)
        info = cgutils.alloca_once(builder, _QUERY_INFO)
        f = builder.inttoptr(
            args[0], ir.FunctionType(i8, [_I8P, _VEC, _VEC, _D, _QUERY_INFO.as_pointer()]).as_pointer()
        )
        a = ir.Constant(_VEC, ir.Undefined)
        a = builder.insert_value(builder.insert_value(a, args[2], 0), args[3], 1)
        b = ir.Constant(_VEC, ir.Undefined)
        b = builder.insert_value(builder.insert_value(b, args[4], 0), args[5], 1)
        hit = builder.call(f, [builder.inttoptr(args[1], _I8P), a, b, args[6], info])
        alpha = builder.load(cgutils.gep_inbounds(builder, info, 0, 3))
        return builder.select(builder.icmp_unsigned("!=", hit, ir.Constant(i8, 0)), alpha,
                              ir.Constant(_D, 2.0))  # fmt: skip

    return sig, codegen


call_segment_alpha: Any = intrinsic(_call_segment_alpha)
