"""Third-party RL libraries on vistrack, each in its own venv: install, run its example, print a table.

For every client (TorchRL, SuperSuit + SB3, Tianshou, RLlib, AgileRL, BenchMARL) and for the
env test suite on pettingzoo 1.26.1 and on AgileRL's pins (pettingzoo 1.26.1, pymunk 7.3.1), a venv under ``.venv-clients/NAME``
(gitignored) gets ``torch==2.13.0`` first (the CPU build), then vistrack (editable) with the
library in one pip call that repeats ``torch==2.13.0``: a library wanting another torch then fails
to resolve instead of pulling a CUDA build. Where a requirement set fails to install, the
next (older) one is tried, and the pip error is kept for the table. The client's example from
``scripts/clients/`` then runs (its last line starts with "OK" on success). A venv is reused
while its requirement set is unchanged (``--fresh`` rebuilds it); full logs are in
``.venv-clients/NAME.install.log`` and ``NAME.run.log``.

    python scripts/check_clients.py                      # everything (~15 min the first time)
    python scripts/check_clients.py --only rllib agilerl
"""

from __future__ import annotations

import argparse
import hashlib
import json
import os
import subprocess
import sys
import time
from dataclasses import dataclass
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
VENVS = ROOT / ".venv-clients"
TORCH = "torch==2.13.0"  # the CPU build the Makefile installs; never let pip swap it


@dataclass(frozen=True)
class Client:
    label: str
    candidates: tuple[tuple[str, ...], ...]  # requirement sets to try, newest first
    dist: str                                 # the distribution whose version the table shows
    command: tuple[str, ...]                  # run from the repo root with the venv's python
    extras: str = ""                          # vistrack extras for this venv
    also: tuple[str, ...] = ()                # further distributions shown beside `dist`


CLIENTS = {
    "torchrl": Client("TorchRL (PettingZooWrapper)", (("torchrl>=0.15,<0.16",), ("torchrl>=0.14,<0.15",)),
                      "torchrl", ("scripts/clients/torchrl_collect.py", "--frames", "2000")),
    "sb3": Client("SuperSuit + SB3 (PPO)", (("supersuit>=3.9", "stable-baselines3>=2.3"),),
                  "supersuit", ("scripts/clients/sb3_supersuit.py", "--steps", "4096", "--games", "3"),
                  also=("stable-baselines3",)),
    "tianshou": Client("Tianshou 2.x (AEC env)", (("tianshou>=2.0,<3",),), "tianshou",
                       ("scripts/clients/tianshou_aec.py", "--epochs", "1", "--steps-per-epoch", "1600")),
    "rllib": Client("RLlib (ParallelPettingZooEnv, PPO)", (("ray[rllib]>=2.40",), ("ray[rllib]>=2.40,<2.61",)),
                    "ray", ("scripts/clients/rllib_ppo.py", "--iterations", "1")),
    # agilerl 2.58 imports peft at `import agilerl.algorithms` but lists it only in its llm extras
    "agilerl": Client("AgileRL (MATD3 tutorial loop)", (("agilerl>=2.58", "peft==0.21.0"), ("agilerl<2.58",)),
                      "agilerl", ("scripts/clients/agilerl_matd3.py", "--steps", "1000")),
    "benchmarl": Client("BenchMARL (MAPPO, custom task)", (("benchmarl>=1.5",), ("benchmarl>=1.4,<1.5",)),
                        "benchmarl", ("scripts/clients/benchmarl_mappo.py", "--frames", "3000"), also=("torchrl",)),
    "pettingzoo126": Client("vistrack env tests on pettingzoo 1.26", (("pettingzoo==1.26.1",),), "pettingzoo",
                            ("-m", "pytest", "tests/envs", "-q", "-p", "no:cacheprovider", "-n", "2"),
                            extras="[test]"),
    # what AgileRL 2.58 pins (pettingzoo<1.27, pymunk<7.4), without AgileRL: the env's own tests there
    "agilerl-pins": Client("vistrack env tests on AgileRL's pins", (("pettingzoo==1.26.1", "pymunk==7.3.1"),),
                           "pymunk", ("-m", "pytest", "tests/envs", "-q", "-p", "no:cacheprovider", "-n", "2"),
                           extras="[test]"),
}

VERSIONS = ("import importlib.metadata as m, json, sys\n"
            "def v(d):\n"
            "    try: return m.version(d)\n"
            "    except m.PackageNotFoundError: return None\n"
            "print(json.dumps({d: v(d) for d in sys.argv[1:]}))\n")


def pip(venv: Path, args: list[str], log: Path) -> tuple[int, str]:
    """Run pip in `venv`, appending to `log`; returns (rc, its last ERROR line or '')."""
    with log.open("a") as out:
        out.write(f"\n$ pip {' '.join(args)}\n")
        out.flush()
        proc = subprocess.run([str(venv / "bin" / "pip"), *args], stdout=out, stderr=subprocess.STDOUT)
    errors = [line for line in log.read_text().splitlines() if line.startswith("ERROR:")]
    return proc.returncode, (errors[-1] if errors else "")


def project_hash() -> str:
    return hashlib.sha256((ROOT / "pyproject.toml").read_bytes()).hexdigest()[:16]


def install(name: str, client: Client, fresh: bool) -> tuple[Path, tuple[str, ...] | None, str]:
    """The client's venv with the first requirement set that installs; (venv, set or None, error).

    A venv installed with one of the client's sets is reused; when vistrack's pyproject.toml has
    changed since, the same pip call runs again in it (new dependencies), and only if that fails
    is the venv rebuilt.
    """
    venv, log = VENVS / name, VENVS / f"{name}.install.log"
    stamp = venv / ".installed"
    if not fresh and stamp.exists():
        done = json.loads(stamp.read_text())
        reqs = tuple(done.get("requirements", ())) if isinstance(done, dict) else ()
        if reqs in client.candidates:
            if done.get("pyproject") == project_hash():
                return venv, reqs, ""
            rc, _ = pip(venv, ["install", "-e", f"{ROOT}{client.extras}", *reqs, TORCH], log)
            if rc == 0:
                stamp.write_text(json.dumps({"requirements": list(reqs), "pyproject": project_hash()}))
                return venv, reqs, ""
    errors = []
    for reqs in client.candidates:
        if venv.exists():
            subprocess.run(["rm", "-rf", str(venv)], check=True)
        log.write_text("")
        subprocess.run([sys.executable, "-m", "venv", str(venv)], check=True)
        pip(venv, ["install", "--quiet", "--upgrade", "pip"], log)
        rc, err = pip(venv, ["install", TORCH], log)
        if rc == 0:
            rc, err = pip(venv, ["install", "-e", f"{ROOT}{client.extras}", *reqs, TORCH], log)
        if rc == 0:
            stamp.write_text(json.dumps({"requirements": list(reqs), "pyproject": project_hash()}))
            return venv, reqs, "; ".join(errors)
        errors.append(f"{' '.join(reqs)}: {err or f'pip exit {rc}'}")
        print(f"  {name}: could not install {' '.join(reqs)}: {err}", file=sys.stderr)
    return venv, None, "; ".join(errors)


def versions(venv: Path, dists: list[str]) -> dict[str, str | None]:
    out = subprocess.run([str(venv / "bin" / "python"), "-c", VERSIONS, *dists], capture_output=True, text=True)
    return json.loads(out.stdout) if out.returncode == 0 else dict.fromkeys(dists)


def run(name: str, client: Client, venv: Path, timeout: float) -> tuple[str, float]:
    """Run the client's example; returns (result, seconds)."""
    env = {**os.environ, "SDL_VIDEODRIVER": "dummy", "MPLBACKEND": "Agg", "PYTHONUNBUFFERED": "1"}
    log = VENVS / f"{name}.run.log"
    start = time.perf_counter()
    try:
        proc = subprocess.run([str(venv / "bin" / "python"), *client.command], cwd=ROOT, env=env,
                              capture_output=True, text=True, timeout=timeout)
    except subprocess.TimeoutExpired:
        return f"FAILED: no result within {timeout:.0f} s", time.perf_counter() - start
    seconds = time.perf_counter() - start
    log.write_text(proc.stdout + "\n--- stderr ---\n" + proc.stderr)
    lines = [line.strip() for line in proc.stdout.splitlines() if line.strip()]
    if proc.returncode == 0 and lines and (lines[-1].startswith("OK") or " passed" in lines[-1]):
        return lines[-1], seconds
    failed = sorted({line.split("::")[-1].split(" ")[0] for line in proc.stdout.splitlines()
                     if line.startswith("FAILED tests/")})  # pytest rows: name the failing tests
    tail = [line for line in (proc.stdout if failed else proc.stderr or proc.stdout).splitlines() if line.strip()]
    named = f" ({', '.join(failed)})" if failed else ""
    return f"FAILED (exit {proc.returncode}): {tail[-1] if tail else 'no output'}{named}", seconds


def check(name: str, client: Client, fresh: bool, timeout: float) -> dict[str, str]:
    print(f"{name}: installing ...", file=sys.stderr, flush=True)
    venv, reqs, errors = install(name, client, fresh)
    if reqs is None:
        return {"library": client.label, "version": "not installed", "pettingzoo": "", "torch": "",
                "pymunk": "", "result": f"FAILED to install: {errors}", "seconds": ""}
    found = versions(venv, [client.dist, *client.also, "pettingzoo", "torch", "pymunk"])
    if found["torch"] != "2.13.0+cpu":
        result, seconds = f"FAILED: pip replaced the CPU torch with {found['torch']}", 0.0
    else:
        print(f"{name}: running {' '.join(client.command)} ...", file=sys.stderr, flush=True)
        result, seconds = run(name, client, venv, timeout)
    if errors:
        result += f" (newer release not installable: {errors})"
    print(f"{name}: {result}", file=sys.stderr, flush=True)
    shown = ", ".join(f"{d} {found[d]}" for d in (client.dist, *client.also))
    return {"library": client.label, "version": shown,
            "pettingzoo": str(found["pettingzoo"]), "torch": str(found["torch"]), "pymunk": str(found["pymunk"]),
            "result": result.replace("|", "/"), "seconds": f"{seconds:.0f}"}


def table(rows: list[dict[str, str]]) -> str:
    keys = ["library", "version", "pettingzoo", "torch", "pymunk", "result", "seconds"]
    lines = ["| " + " | ".join(keys) + " |", "|" + "---|" * len(keys)]
    lines += ["| " + " | ".join(row[k] for k in keys) + " |" for row in rows]
    return "\n".join(lines)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--only", nargs="+", choices=sorted(CLIENTS), help="check only these clients")
    parser.add_argument("--fresh", action="store_true", help="rebuild the venvs even if they are installed")
    parser.add_argument("--timeout", type=float, default=900.0, help="seconds per example (default: %(default)s)")
    args = parser.parse_args()
    VENVS.mkdir(exist_ok=True)
    rows = [check(name, CLIENTS[name], args.fresh, args.timeout) for name in (args.only or CLIENTS)]
    print(table(rows))
    return 0 if all(not row["result"].startswith("FAILED") for row in rows) else 1


if __name__ == "__main__":
    sys.exit(main())
