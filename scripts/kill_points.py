"""kill -9 a `flockform run` at given delays; report what `load_run` says and whether a rerun leaves temp files.

    PYTHONPATH=src python scripts/kill_points.py --out /tmp/kill9 3 5 7 9 12 16

Each delay (seconds after start) kills one run of ``polygon-failures`` (60 s
simulated, figures and a GIF animation, so that the kill lands in the
simulation, the trajectory write, the figures or the animation depending on
the machine's speed), then reruns a short version into the same folder.
One JSON line per delay.
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

from flockform import load_run


def _temps(folder: Path) -> list[str]:
    return sorted(str(f.relative_to(folder)) for f in folder.rglob("*") if ".tmp-" in f.name) if folder.exists() else []


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("delays", type=float, nargs="+")
    ap.add_argument("--out", type=Path, required=True, help="scratch folder (emptied first)")
    args = ap.parse_args()
    shutil.rmtree(args.out, ignore_errors=True)
    args.out.mkdir(parents=True)
    cli = [sys.executable, "-c", "from flockform.cli import entry; entry()", "run", "polygon-failures"]
    for delay in args.delays:
        out = args.out / f"kill-{delay:g}s"
        proc = subprocess.Popen([*cli, "--animate", "--format", "gif", "--set", "simulation.t_final=60", "--out", str(out)],
                                stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, env=os.environ)
        time.sleep(delay)
        proc.send_signal(signal.SIGKILL)
        proc.wait()
        left = _temps(out)
        try:
            run = load_run(out)
            verdict = f"loaded, complete={run.complete}, status={run.meta.get('status')}"
        except (FileNotFoundError, ValueError) as err:
            verdict = f"{type(err).__name__}: {err}"
        rerun = subprocess.run([*cli, "--no-figures", "--set", "simulation.t_final=5", "--out", str(out)], capture_output=True, env=os.environ)
        print(json.dumps({"delay_s": delay, "temp_files_after_kill": left, "load_run_after_kill": verdict,
                          "rerun_exit": rerun.returncode, "temp_files_after_rerun": _temps(out), "rerun_complete": load_run(out).complete}))


if __name__ == "__main__":
    main()
