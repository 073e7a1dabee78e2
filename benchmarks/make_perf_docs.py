"""Run the benchmarks and write their output to docs/perf/NAME.md, the files docs/performance.md shows.

    python benchmarks/make_perf_docs.py                 # every benchmark below (about an hour, quiet machine)
    python benchmarks/make_perf_docs.py bench_scale     # some of them
    python benchmarks/make_perf_docs.py --list

Each file starts with what was run and where: the command, the date, the git commit, the CPU model and
core count, and the load average before and after.  A script with a ``--markdown`` option writes its own
table; the output of the others is kept verbatim in a code block.  Nothing in docs/perf is typed by hand:
to change a number, rerun its benchmark.  ``bench_vs_phantom*`` need Phantom's EOS loop
(../shared/phantom_driver, built outside the project; ``$PHANTOM_EOS_DRIVER`` or ``--driver``) and are
skipped, with a message, without it.  Run on a quiet machine, one benchmark at a time (this script does).
"""
from __future__ import annotations

import argparse
import os
import platform
import subprocess
import sys
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
OUT = ROOT / "docs" / "perf"

# name -> (script, arguments, writes Markdown itself, needs the Phantom driver)
BENCHMARKS: dict[str, tuple[str, list[str], bool, bool]] = {
    "bench_vs_phantom": ("bench_vs_phantom.py", ["--n", "1000000", "--markdown"], True, True),
    "bench_vs_phantom_1e7": ("bench_vs_phantom.py", ["--n", "10000000", "--ieos", "2", "3", "12", "--sets", "2",
                                                     "--reps", "3", "--markdown"], True, True),
    "bench_startup": ("bench_startup.py", ["--markdown"], True, False),
    "bench_eos": ("bench_eos.py", ["--n", "1000000"], False, False),
    "bench_scale": ("bench_scale.py", ["--n", "1000000", "10000000", "100000000", "--repeats", "2", "--markdown"],
                    True, False),
    "bench_splash": ("bench_splash.py", ["--n", "1000000", "10000000", "--markdown"], True, False),
    "bench_batch": ("bench_batch.py", ["--dumps", "60", "--n", "300000", "--markdown"], True, False),
    "bench_batch_small": ("bench_batch.py", ["--dumps", "60", "--sample", "star_00000", "--markdown"], True, False),
    "bench_selection": ("bench_selection.py", ["--n", "10000000", "--markdown"], True, False),
    "bench_idealplusrad": ("bench_idealplusrad.py", ["--n", "1000000"], False, False),
    "bench_gasradrec": ("bench_gasradrec.py", ["--n", "100000"], False, False),
    "bench_helmholtz": ("bench_helmholtz.py", ["--no-plot"], False, False),
    "bench_mesa": ("bench_mesa.py", [], False, False),
    "bench_tabulated_small": ("bench_tabulated_small.py", [], False, False),
}


def _cpu() -> str:
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or platform.machine()


def _commit() -> str:
    try:
        return subprocess.run(["git", "-C", str(ROOT), "rev-parse", "--short", "HEAD"], capture_output=True,
                              text=True, check=True).stdout.strip()
    except (OSError, subprocess.CalledProcessError):
        return "unknown"


def run(name: str, driver: str | None) -> bool:
    script, args, markdown, needs_driver = BENCHMARKS[name]
    env = dict(os.environ)
    if needs_driver:
        if not driver or not Path(driver).is_file():
            print(f"{name}: skipped (no Phantom driver: --driver or $PHANTOM_EOS_DRIVER)", file=sys.stderr)
            return False
        args = [*args, "--driver", driver]
    cmd = [sys.executable, str(HERE / script), *args]
    shown = " ".join(["python", f"benchmarks/{script}", *[a for a in args if a != driver and a != "--driver"]])
    load0 = os.getloadavg()
    t0 = time.time()
    print(f"{name}: {shown}", file=sys.stderr, flush=True)
    res = subprocess.run(cmd, capture_output=True, text=True, env=env, cwd=ROOT)
    load1 = os.getloadavg()
    if res.returncode != 0:
        print(f"{name}: failed (exit {res.returncode}); docs/perf/{name}.md left as it was\n{res.stderr[-2000:]}",
              file=sys.stderr)
        return False
    head = (f"*`{shown}`, run {time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime(t0))} at commit `{_commit()}` "
            f"on {_cpu()} ({os.cpu_count()} cores, {platform.system()} {platform.release()}), "
            f"load average {load0[0]:.2f} before, {load1[0]:.2f} after; {time.time() - t0:.0f} s in all.*\n\n")
    body = res.stdout.replace(f"{ROOT}/", "").rstrip() + "\n"  # paths relative to the checkout
    if not markdown:
        body = "```text\n" + body + "```\n"
    OUT.mkdir(exist_ok=True)
    tmp = OUT / f".{name}.md.tmp"
    tmp.write_text(head + body)
    tmp.replace(OUT / f"{name}.md")
    print(f"{name}: docs/perf/{name}.md ({time.time() - t0:.0f} s)", file=sys.stderr, flush=True)
    return True


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("names", nargs="*", help="benchmarks to run (default: all)")
    ap.add_argument("--driver", default=os.environ.get("PHANTOM_EOS_DRIVER"))
    ap.add_argument("--list", action="store_true")
    a = ap.parse_args()
    if a.list:
        for name, (script, args, _md, _drv) in BENCHMARKS.items():
            print(f"{name:24} python benchmarks/{script} {' '.join(args)}")
        return
    unknown = [n for n in a.names if n not in BENCHMARKS]
    if unknown:
        ap.error(f"unknown benchmark(s) {', '.join(unknown)}; --list shows them")
    ok = [run(n, a.driver) for n in (a.names or list(BENCHMARKS))]
    sys.exit(0 if all(ok) else 1)


if __name__ == "__main__":
    main()
