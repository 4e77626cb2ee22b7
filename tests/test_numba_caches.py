"""numba's on-disk cache of a kernel that calls a function of another file (modelkit.numba_caches)."""
from __future__ import annotations

import subprocess
import sys
import textwrap
from pathlib import Path

KEYED = "from pathlib import Path\nfrom modelkit.numba_caches import key_caches_by_package\n" \
        "key_caches_by_package(Path(__file__).parent)\n"
KERNEL = textwrap.dedent("""
    from numba import njit
    from .helper import scale

    @njit(cache=True)
    def kernel(x):
        return scale(x)
""")
HELPER = textwrap.dedent("""
    from numba import njit

    @njit(cache=True)
    def scale(x):
        return {factor} * x
""")


def python(root: Path, code: str) -> str:
    run = subprocess.run([sys.executable, "-c", code], cwd=root, capture_output=True, text=True, timeout=300)
    assert run.returncode == 0, run.stderr[-2000:]
    return run.stdout.strip()


def kernel_result(root: Path) -> float:
    return float(python(root, "from pkg.kernel import kernel; print(kernel(1.0))"))


def package(root: Path, init: str) -> Path:
    pkg = root / "pkg"
    pkg.mkdir()
    (pkg / "__init__.py").write_text(init)
    (pkg / "kernel.py").write_text(KERNEL)
    (pkg / "helper.py").write_text(HELPER.format(factor=2.0))
    return pkg


def test_a_kernel_follows_a_change_in_the_file_it_calls(tmp_path):
    pkg = package(tmp_path, KEYED)
    assert kernel_result(tmp_path) == 2.0
    assert kernel_result(tmp_path) == 2.0            # from the cache
    assert list((pkg / "__pycache__").glob("kernel.kernel-*.nbi"))
    (pkg / "helper.py").write_text(HELPER.format(factor=3.0))
    assert kernel_result(tmp_path) == 3.0            # the kernel's own file did not change
    (pkg / "helper.py").write_text(HELPER.format(factor=2.0))
    assert kernel_result(tmp_path) == 2.0            # and back


def test_a_process_on_old_sources_writes_no_cache_that_newer_sources_take(tmp_path):
    """A process that imported the package before an edit compiles (lazily, from what it imported)
    after it: the cache it writes is keyed by the old sources."""
    pkg = package(tmp_path, KEYED)
    helper = pkg / "helper.py"
    assert python(tmp_path, textwrap.dedent(f"""
        from pathlib import Path
        from pkg.kernel import kernel
        Path({str(helper)!r}).write_text({HELPER.format(factor=3.0)!r})
        print(kernel(1.0))
    """)) == "2.0"
    assert kernel_result(tmp_path) == 3.0


def test_without_the_key_numba_keeps_the_old_copy(tmp_path):
    """What the key is for: numba alone gives the old number (if it ever stops doing so, the key
    is no longer needed)."""
    pkg = package(tmp_path, "")
    assert kernel_result(tmp_path) == 2.0
    (pkg / "helper.py").write_text(HELPER.format(factor=3.0))
    assert kernel_result(tmp_path) == 2.0


def test_a_dangling_link_among_the_sources_does_not_stop_the_import(tmp_path):
    pkg = package(tmp_path, KEYED)
    (pkg / ".#helper.py").symlink_to(tmp_path / "nowhere")    # an editor's lock link
    assert kernel_result(tmp_path) == 2.0
