#!/usr/bin/env python3
"""Reference side of fluentpick-msgs' encoding test (tests/reference.rs).

Usage: reference_check.py PYTHON_TYPES_DIR < cases.jsonl > answers.jsonl

PYTHON_TYPES_DIR holds the classes the official `lcm-gen -p` made from the same .lcm files.
Each input line is {"type": "pkg.name_t", "json": {...}, "hex": "..."}: a value and the bytes
fluentpick encoded for it. Each output line answers with the class's fingerprint, the bytes
the reference encodes for the same value, the value the reference decodes from fluentpick's
bytes (as JSON, in fluentpick's JSON form) and the reference's re-encoding of that.
"""

import importlib
import json
import struct
import sys

sys.path.insert(0, sys.argv[1])

try:
    import numpy

    def f32_shortest(v):
        # numpy prints float32 in its shortest round-trip form, as Rust's Display does
        return float(str(numpy.float32(v)))
except ImportError:  # pragma: no cover - the venv has numpy

    def f32_shortest(v):
        for digits in range(1, 10):
            s = "%.*g" % (digits, v)
            if struct.unpack(">f", struct.pack(">f", float(s)))[0] == v:
                return float(s)
        return v

INTEGERS = {"int8_t", "int16_t", "int32_t", "int64_t", "byte"}


def class_of(typename):
    package, _, name = typename.rpartition(".")
    module = importlib.import_module(package if package else name)
    return getattr(module, name)


def fields(cls):
    return zip(cls.__slots__, cls.__typenames__, cls.__dimensions__)


def from_json(typename, dims, v):
    if dims:
        return [from_json(typename, dims[1:], x) for x in v]
    if typename in ("float", "double"):
        return float(v)
    if typename == "boolean":
        return bool(v)
    if typename == "string":
        return v
    if typename in INTEGERS:
        return int(v)
    cls = class_of(typename)
    obj = cls()
    for name, tn, d in fields(cls):
        setattr(obj, name, from_json(tn, d or [], v[name]))
    return obj


def float_json(v):
    if v != v:
        return "NaN"
    if v in (float("inf"), float("-inf")):
        return "inf" if v > 0 else "-inf"
    return v


def to_json(typename, dims, v):
    if dims:
        return [to_json(typename, dims[1:], x) for x in v]
    if typename == "float":
        return float_json(f32_shortest(v))
    if typename == "double":
        return float_json(float(v))
    if typename == "boolean":
        return bool(v)
    if typename == "string":
        return v
    if typename in INTEGERS:
        return int(v)
    return {name: to_json(tn, d or [], getattr(v, name)) for name, tn, d in fields(class_of(typename))}


def answer(case):
    cls = class_of(case["type"])
    out = {"type": case["type"], "fp": "%016x" % struct.unpack(">Q", cls._get_packed_fingerprint())[0]}
    try:
        out["enc"] = from_json(case["type"], [], case["json"]).encode().hex()
    except Exception as e:  # report, do not stop: the Rust side prints every failure
        out["enc_error"] = repr(e)
    try:
        decoded = cls.decode(bytes.fromhex(case["hex"]))
        out["dec"] = to_json(case["type"], [], decoded)
        out["reenc"] = decoded.encode().hex()
    except Exception as e:
        out["dec_error"] = repr(e)
    return out


for line in sys.stdin:
    if line.strip():
        sys.stdout.write(json.dumps(answer(json.loads(line))) + "\n")
