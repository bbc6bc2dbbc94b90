"""The render process's malloc policy (server/worker/launch.py, _keep_freed_heap): a block
of a few MiB, such as a render's image arrays, comes from the heap, not a fresh mapping
whose pages the kernel must fault in again on every render (docs/benchmarks.md)."""

from __future__ import annotations

import subprocess
import sys
import textwrap

# In a child of its own: mallopt changes a process for good.  glibc's mallinfo2 counts the
# blocks mmapped for single allocations (hblks): +1 for a 4 MiB bytearray under glibc's
# defaults (128 KiB), +0 once the render process's policy is set.
PROBE = textwrap.dedent("""
    import ctypes, ctypes.util, sys
    from server.worker.launch import _keep_freed_heap

    class Info(ctypes.Structure):
        _fields_ = [(n, ctypes.c_size_t) for n in ("arena", "ordblks", "smblks", "hblks", "hblkhd",
                                                   "usmblks", "fsmblks", "uordblks", "fordblks", "keepcost")]

    libc = ctypes.CDLL(ctypes.util.find_library("c"))
    libc.mallinfo2.restype = Info
    if sys.argv[1] == "policy":
        assert _keep_freed_heap()
    before = libc.mallinfo2().hblks
    block = bytearray(4 << 20)
    print(libc.mallinfo2().hblks - before)
""")


def mapped_blocks(mode: str) -> int:
    out = subprocess.run([sys.executable, "-c", PROBE, mode], capture_output=True, text=True, check=True)
    return int(out.stdout.strip())


def test_a_render_processs_image_sized_blocks_come_from_the_heap():
    assert mapped_blocks("default") == 1  # the probe sees glibc's default: a mapping
    assert mapped_blocks("policy") == 0


def test_the_render_process_sets_the_policy_first(monkeypatch):
    import server.worker.launch as launch

    calls = []
    monkeypatch.setattr(launch, "_limit_memory", lambda mb: calls.append("limit"))
    monkeypatch.setattr(launch, "_keep_freed_heap", lambda: calls.append("heap"))
    monkeypatch.setattr(launch.os, "nice", lambda n: calls.append("nice"))
    monkeypatch.setattr(launch.importlib, "import_module", lambda name: type("M", (), {"serve": staticmethod(lambda c, cfg: calls.append("serve"))}))
    monkeypatch.setenv("OMP_NUM_THREADS", "1")  # render_process sets it: restored after
    launch.render_process(None, {})
    assert calls == ["limit", "heap", "nice", "serve"]
