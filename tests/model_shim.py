"""A native model (fmus/native, model.h) compiled with its generated header and the test shim
(tests/native/model_shim.c) into a library the tests call through ctypes."""
import ctypes
import subprocess
from pathlib import Path

from pneumaroll.fmus.builder.native_build import NATIVE_DIR
from pneumaroll.fmus.builder.native_tables import HEADER_NAME
from pneumaroll.kernel_native import zig_cc

SHIM = Path(__file__).resolve().parent / "native" / "model_shim.c"
D = ctypes.c_double
DP = ctypes.POINTER(D)


def load_shim(folder, header, c_files):
    """The library of ``c_files`` of ``fmus/native`` with ``header`` as model_generated.h,
    compiled in ``folder`` as the FMUs are (no fused multiply-add), its shim calls typed."""
    folder = Path(folder)
    (folder / HEADER_NAME).write_text(header)
    command = zig_cc(RuntimeError("ziglang missing")) + [
        "-shared", "-fPIC", "-O2", "-std=c11", "-ffp-contract=off", "-I", str(folder), "-I",
        str(NATIVE_DIR), "-o", str(folder / "model.so")] + [
        str(NATIVE_DIR / name) for name in c_files] + [str(SHIM), "-lm"]
    subprocess.run(command, check=True)
    lib = ctypes.CDLL(str(folder / "model.so"))
    lib.shim_new.restype = ctypes.c_void_p
    lib.shim_last.restype = ctypes.c_char_p
    lib.shim_start.restype = D
    for name, args in (("shim_initialize", [ctypes.c_void_p, DP]),
                       ("shim_step", [ctypes.c_void_p, DP, DP, D, D]),
                       ("shim_get_state", [ctypes.c_void_p, DP]),
                       ("shim_set_state", [ctypes.c_void_p, DP]),
                       ("shim_free", [ctypes.c_void_p])):
        getattr(lib, name).argtypes = args
    return lib
