"""The extension keeps out of the interpreter's way: no libtorch of its own
(a user's `import torch` brings one) and no allocator override."""

import ctypes
import subprocess
import sys

import wtln._core


def test_no_libtorch_is_loaded_with_the_extension():
    # In a fresh interpreter: this one may have imported torch for other tests.
    probe = "import wtln; envs = wtln.ExploreVectorEnv(num_envs=1); print(open('/proc/self/maps').read())"
    loaded = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True, check=True).stdout
    assert "_core" in loaded
    assert "libtorch" not in loaded and "libc10" not in loaded


def test_malloc_is_the_c_librarys():
    own = ctypes.CDLL(wtln._core.__file__)
    process = ctypes.CDLL(None)
    assert ctypes.cast(own.malloc, ctypes.c_void_p).value == ctypes.cast(process.malloc, ctypes.c_void_p).value


def test_the_type_stub_names_what_the_extension_has():
    """`_core.pyi` (shipped with `py.typed`) lists exactly the extension's
    public methods, so type checkers and editors see the real API."""
    import ast
    from pathlib import Path

    import wtln
    from wtln import _core

    package = Path(wtln.__file__).parent
    assert (package / "py.typed").exists()
    stub = ast.parse((package / "_core.pyi").read_text())
    (core,) = [n for n in stub.body if isinstance(n, ast.ClassDef) and n.name == "VecCore"]
    stubbed = {f.name for f in core.body if isinstance(f, ast.FunctionDef) and f.name != "__init__"}
    real = {name for name in dir(_core.VecCore) if not name.startswith("_")}
    assert stubbed == real
