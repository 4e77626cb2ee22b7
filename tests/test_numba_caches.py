"""numba's on-disk cache of a kernel that calls a function of another file (modelkit.numba_caches)."""
from __future__ import annotations

import subprocess
import sys
import textwrap
from pathlib import Path

INIT = textwrap.dedent("""
    from pathlib import Path
    {check}
""")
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
CHECK = "from modelkit.numba_caches import drop_stale_caches; drop_stale_caches(Path(__file__).parent)"


def kernel_result(root: Path) -> float:
    run = subprocess.run([sys.executable, "-c", "from pkg.kernel import kernel; print(kernel(1.0))"], cwd=root,
                         capture_output=True, text=True, timeout=300)
    assert run.returncode == 0, run.stderr[-2000:]
    return float(run.stdout.strip())


def package(root: Path, check: str) -> Path:
    pkg = root / "pkg"
    pkg.mkdir()
    (pkg / "__init__.py").write_text(INIT.format(check=check))
    (pkg / "kernel.py").write_text(KERNEL)
    (pkg / "helper.py").write_text(HELPER.format(factor=2.0))
    return pkg


def test_a_kernel_follows_a_change_in_the_file_it_calls(tmp_path):
    pkg = package(tmp_path, CHECK)
    assert kernel_result(tmp_path) == 2.0
    assert kernel_result(tmp_path) == 2.0            # from the cache
    (pkg / "helper.py").write_text(HELPER.format(factor=3.0))
    assert kernel_result(tmp_path) == 3.0            # the kernel's own file did not change


def test_without_the_check_numba_keeps_the_old_copy(tmp_path):
    """What the check is for: numba alone gives the old number (if it ever stops doing so, the
    check is no longer needed)."""
    pkg = package(tmp_path, "")
    assert kernel_result(tmp_path) == 2.0
    (pkg / "helper.py").write_text(HELPER.format(factor=3.0))
    assert kernel_result(tmp_path) == 2.0
