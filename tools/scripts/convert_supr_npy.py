#!/usr/bin/python3
"""Converts a released SUPR / SUPR-Foot model file (.npy holding a pickled dict, or a plain
.pkl pickle) to the plain-array .npz that footscan loads (docs/models.md).

    /usr/bin/python3 tools/scripts/convert_supr_npy.py supr_foot_right.npy supr_foot_right.npz

Needs only Debian's python3-numpy. Neither chumpy nor scipy has to be installed: pickled
chumpy objects (e.g. `shapedirs`) and scipy.sparse matrices (e.g. `J_regressor`) are mapped
to stand-ins that capture their pickled state, and their arrays are taken from that state.
The output holds v_template, shapedirs, posedirs, weights, kintree_table, J_regressor, f (and J
when present) as float64 / integer arrays; other keys are dropped and listed. Exit status 0 on
success, 1 with a message naming the key on bad input.
"""

import argparse
import pickle
import sys

import numpy as np

REQUIRED = ("v_template", "shapedirs", "posedirs", "weights", "kintree_table", "J_regressor",
            "f")
OPTIONAL = ("J",)


class ChumpyStandIn:
    """Takes the place of any chumpy class; keeps the pickled state (chumpy's Ch keeps its
    value in the state key 'x')."""

    def __new__(cls, *args, **kwargs):
        return object.__new__(cls)

    def __init__(self, *args, **kwargs):
        self.state = {}

    def __setstate__(self, state):
        self.state = state if isinstance(state, dict) else {"state": state}

    def to_array(self):
        value = self.state.get("x")
        if isinstance(value, ChumpyStandIn):
            return value.to_array()
        if isinstance(value, np.ndarray):
            return value
        arrays = [v for v in self.state.values() if isinstance(v, np.ndarray)]
        if not arrays:
            raise ValueError("chumpy object without an array in its state (keys: %s)" %
                             ", ".join(sorted(map(str, self.state))))
        return max(arrays, key=lambda a: a.size)


class SparseStandIn:
    """Takes the place of scipy.sparse csc/csr/coo matrices; densifies from the state."""

    format_name = "csc"

    def __new__(cls, *args, **kwargs):
        return object.__new__(cls)

    def __init__(self, *args, **kwargs):
        self.state = {}

    def __setstate__(self, state):
        self.state = state

    def to_array(self):
        s = self.state
        shape = tuple(s.get("_shape", s.get("shape")))
        dense = np.zeros(shape, dtype=np.float64)
        if self.format_name == "coo":
            np.add.at(dense, (np.asarray(s["row"]), np.asarray(s["col"])), s["data"])
            return dense
        indptr, indices, data = s["indptr"], s["indices"], s["data"]
        for outer in range(len(indptr) - 1):
            for k in range(indptr[outer], indptr[outer + 1]):
                if self.format_name == "csc":
                    dense[indices[k], outer] += data[k]
                else:
                    dense[outer, indices[k]] += data[k]
        return dense


def sparse_class(format_name):
    return type("SparseStandIn_" + format_name, (SparseStandIn,), {"format_name": format_name})


class ModelUnpickler(pickle.Unpickler):
    def find_class(self, module, name):
        if module == "chumpy" or module.startswith("chumpy."):
            return ChumpyStandIn
        if module.startswith("scipy.sparse"):
            for format_name in ("csc", "csr", "coo"):
                if name.startswith(format_name):
                    return sparse_class(format_name)
            raise pickle.UnpicklingError("unsupported scipy.sparse class %s.%s" % (module, name))
        return super().find_class(module, name)


def read_model_dict(path):
    with open(path, "rb") as stream:
        magic = stream.read(6)
        stream.seek(0)
        if magic == b"\x93NUMPY":
            version = np.lib.format.read_magic(stream)
            if version == (1, 0):
                shape, _, dtype = np.lib.format.read_array_header_1_0(stream)
            else:
                shape, _, dtype = np.lib.format.read_array_header_2_0(stream)
            if not dtype.hasobject:
                raise ValueError("%s holds a plain %s array of shape %s, not a pickled dict" %
                                 (path, dtype, shape))
        data = ModelUnpickler(stream, encoding="latin1").load()
    if isinstance(data, np.ndarray) and data.dtype.hasobject and data.shape == ():
        data = data.item()
    if not isinstance(data, dict):
        raise ValueError("%s holds a %s, expected a dict of model arrays" %
                         (path, type(data).__name__))
    return data


def to_array(key, value):
    if isinstance(value, (ChumpyStandIn, SparseStandIn)):
        value = value.to_array()
    array = np.asarray(value)
    if array.dtype.hasobject:
        raise ValueError("key %s: could not turn a %s into a numeric array" %
                         (key, type(value).__name__))
    return array


def convert(model, keep_float32):
    out = {}
    missing = [k for k in REQUIRED if k not in model]
    if missing:
        raise ValueError("missing key(s) %s (present: %s)" %
                         (", ".join(missing), ", ".join(sorted(map(str, model)))))
    for key in REQUIRED + OPTIONAL:
        if key not in model:
            continue
        array = to_array(key, model[key])
        if key in ("kintree_table",):
            array = array.astype(np.int64)
        elif key == "f":
            array = array.astype(np.int32)
        elif not keep_float32 or array.dtype != np.float32:
            array = array.astype(np.float64)
        out[key] = np.ascontiguousarray(array)
    nv, nj = out["v_template"].shape[0], out["kintree_table"].shape[1]
    expected = {"v_template": (nv, 3), "posedirs": (nv, 3, 4 * nj), "weights": (nv, nj),
                "f": (out["f"].shape[0], 3)}
    for key, shape in expected.items():
        if out[key].shape != shape:
            raise ValueError("key %s: shape %s, expected %s (V=%d, J=%d)" %
                             (key, out[key].shape, shape, nv, nj))
    if out["shapedirs"].ndim != 3 or out["shapedirs"].shape[:2] != (nv, 3):
        raise ValueError("key shapedirs: shape %s, expected (%d, 3, B)" %
                         (out["shapedirs"].shape, nv))
    regressor = out["J_regressor"].shape
    if regressor not in ((3 * nj, 3 * nv + 1), (nj, nv)):
        raise ValueError("key J_regressor: shape %s, expected (%d, %d) or (%d, %d)" %
                         (regressor, 3 * nj, 3 * nv + 1, nj, nv))
    dropped = sorted(str(k) for k in model if k not in out)
    return out, dropped


def main(argv):
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("input", help="released model file (.npy pickled dict or .pkl)")
    parser.add_argument("output", help="output .npz")
    parser.add_argument("--compress", action="store_true", help="deflate the arrays")
    parser.add_argument("--keep-float32", action="store_true",
                        help="keep float32 arrays as float32 (default: float64)")
    args = parser.parse_args(argv)
    try:
        arrays, dropped = convert(read_model_dict(args.input), args.keep_float32)
    except (OSError, ValueError, KeyError, pickle.UnpicklingError) as error:
        print("convert_supr_npy: %s: %s" % (args.input, error), file=sys.stderr)
        return 1
    # A file object keeps numpy from appending ".npz" to other names.
    with open(args.output, "wb") as stream:
        (np.savez_compressed if args.compress else np.savez)(stream, **arrays)
    print("convert_supr_npy: wrote %s: V=%d, J=%d, B=%d, F=%d%s" %
          (args.output, arrays["v_template"].shape[0], arrays["kintree_table"].shape[1],
           arrays["shapedirs"].shape[2], arrays["f"].shape[0],
           "; dropped keys: " + ", ".join(dropped) if dropped else ""))
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
