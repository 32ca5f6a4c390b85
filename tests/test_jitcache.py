"""The on-disk JIT cache: a per-user folder keyed by the sources, off when it cannot be written."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

from flockform import jitcache

SRC = str(Path(__file__).resolve().parents[1] / "src")


def test_cache_dir_is_keyed_by_the_sources(tmp_path, monkeypatch):
    monkeypatch.setenv("NUMBA_CACHE_DIR", str(tmp_path))
    monkeypatch.delenv("FLOCKFORM_JIT_CACHE", raising=False)
    chosen = jitcache.resolve_cache_dir()
    assert chosen == os.path.join(str(tmp_path), jitcache.source_key())
    assert os.path.isdir(chosen)


def test_cache_off_by_environment(tmp_path, monkeypatch):
    monkeypatch.setenv("NUMBA_CACHE_DIR", str(tmp_path))
    monkeypatch.setenv("FLOCKFORM_JIT_CACHE", "0")
    assert jitcache.resolve_cache_dir() is None


def test_cache_off_when_the_folder_cannot_be_created(tmp_path, monkeypatch):
    blocker = tmp_path / "not-a-folder"
    blocker.write_text("a file where the cache folder would go")
    monkeypatch.setenv("NUMBA_CACHE_DIR", str(blocker / "numba"))
    monkeypatch.delenv("FLOCKFORM_JIT_CACHE", raising=False)
    assert jitcache.resolve_cache_dir() is None


def _run(code: str, env: dict) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, timeout=300)


def test_a_second_process_loads_the_kernels_from_disk(tmp_path):
    code = (
        "import numpy as np\n"
        "from flockform.terms.cells import build_cells\n"
        "from flockform.jitcache import cache_dir\n"
        "ok = build_cells(np.zeros((3, 2)), np.ones(3, dtype=bool), 1.0, 10)[0]\n"
        "print(cache_dir(), ok, sum(build_cells.stats.cache_hits.values()))\n"
    )
    env = {**os.environ, "PYTHONPATH": SRC, "NUMBA_CACHE_DIR": str(tmp_path)}
    env.pop("FLOCKFORM_JIT_CACHE", None)
    first = _run(code, env)
    assert first.returncode == 0, first.stderr
    folder, ok, hits = first.stdout.split()
    assert folder.startswith(str(tmp_path)) and ok == "True"
    assert list(Path(folder).rglob("*build_cells*.nbi")), "the first process wrote no cache index"
    second = _run(code, env)
    assert second.returncode == 0, second.stderr
    assert int(second.stdout.split()[2]) >= 1  # loaded, not compiled


def test_read_only_cache_still_runs_the_kernels(tmp_path):
    env = {**os.environ, "PYTHONPATH": SRC, "FLOCKFORM_JIT_CACHE": "0"}
    code = "import numpy as np\nfrom flockform.terms.cells import build_cells\nfrom flockform.jitcache import JIT_CACHE\nprint(JIT_CACHE, build_cells(np.zeros((3, 2)), np.ones(3, dtype=bool), 1.0, 10)[0])\n"
    out = _run(code, env)
    assert out.returncode == 0, out.stderr
    assert out.stdout.split() == ["False", "True"]


def test_openmp_threads_sleep_unless_the_environment_says_otherwise():
    code = "import os\nimport flockform.terms.kernels\nprint(os.environ['OMP_WAIT_POLICY'])\n"
    env = {**os.environ, "PYTHONPATH": SRC, "FLOCKFORM_JIT_CACHE": "0"}
    env.pop("OMP_WAIT_POLICY", None)
    out = _run(code, env)
    assert out.returncode == 0, out.stderr
    assert out.stdout.split() == ["PASSIVE"]
    out = _run(code, {**env, "OMP_WAIT_POLICY": "active"})
    assert out.stdout.split() == ["active"]
