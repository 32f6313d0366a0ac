"""Run the env's motion and contact tests under other pymunk releases, each in a throwaway venv.

The package admits ``pymunk>=7.0,<8``; contact must not depend on the release (see
`vistrack.envs.contact`). For each version this makes a temporary venv holding only that pymunk,
puts this interpreter's site-packages (and so vistrack and every other dependency) behind it,
runs the tests and prints a table. CI runs it for 7.3.1 after the suite (`.ci/run`).

    python scripts/check_pymunk.py --versions 7.3.1 7.4.0
"""

from __future__ import annotations

import argparse
import os
import site
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
TESTS = ["tests/envs/test_contact.py", "tests/envs/test_world.py", "tests/envs/test_env.py",
         "tests/envs/test_determinism.py", "tests/envs/test_visibility.py"]


def check(version: str, tests: list[str]) -> tuple[bool, str]:
    """(passed, last line of pytest's output) for one pymunk version."""
    with tempfile.TemporaryDirectory(prefix=f"pymunk-{version}-") as tmp:
        venv = Path(tmp) / "venv"
        subprocess.run([sys.executable, "-m", "venv", str(venv)], check=True)
        py = venv / "bin" / "python"
        pip = subprocess.run([str(py), "-m", "pip", "install", "--quiet", f"pymunk=={version}"],
                             capture_output=True, text=True)
        if pip.returncode != 0:
            return False, f"pip install pymunk=={version} failed: {pip.stderr.strip().splitlines()[-1]}"
        own = subprocess.run([str(py), "-c", "import site; print(site.getsitepackages()[0])"],
                             capture_output=True, text=True, check=True).stdout.strip()
        # behind the venv's own site-packages: its pymunk wins, everything else comes from here
        lines = [f"import site; site.addsitedir({p!r})" for p in site.getsitepackages()]
        Path(own, "zz_parent_env.pth").write_text("\n".join(lines) + "\n")
        got = subprocess.run([str(py), "-c", "import pymunk; print(pymunk.version)"],
                             capture_output=True, text=True, check=True).stdout.strip()
        if got != version:
            return False, f"the venv imports pymunk {got}, not {version}"
        env = {**os.environ, "SDL_VIDEODRIVER": "dummy", "MPLBACKEND": "Agg"}
        run = subprocess.run([str(py), "-m", "pytest", "-q", "-p", "no:cacheprovider", *tests],
                             cwd=ROOT, env=env, capture_output=True, text=True)
        tail = [ln for ln in run.stdout.strip().splitlines() if ln.strip()]
        return run.returncode == 0, tail[-1] if tail else run.stderr.strip()[-200:]


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--versions", nargs="+", default=["7.3.1"], help="pymunk versions to test")
    parser.add_argument("--tests", nargs="+", default=TESTS, help="test files (repository-relative)")
    args = parser.parse_args()
    rows = []
    for version in args.versions:
        t0 = time.perf_counter()
        ok, line = check(version, args.tests)
        rows.append((version, ok, line, time.perf_counter() - t0))
    print(f"{'pymunk':<8}  {'result':<6}  {'time':>6}  pytest")
    for version, ok, line, secs in rows:
        print(f"{version:<8}  {'pass' if ok else 'FAIL':<6}  {secs:5.0f}s  {line}")
    return 0 if all(ok for _, ok, _, _ in rows) else 1


if __name__ == "__main__":
    sys.exit(main())
