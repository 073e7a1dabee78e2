"""Regenerate every generated figure of the docs in one go, at one commit: each benchmark's output into
docs/perf/NAME.md (the files docs/performance.md and docs/benchmarks.md show) and docs/validation.md
(docs/make_validation.py, the worst errors against Phantom's own numbers).

    python benchmarks/make_perf_docs.py --driver PATH/TO/eosdrv   # everything (under an hour, quiet machine)
    python benchmarks/make_perf_docs.py bench_scale validation    # some of them
    python benchmarks/make_perf_docs.py --quick                   # a smoke test of the machinery: tiny sizes,
                                                                  # into benchmarks/results/perf-quick, never docs/
    python benchmarks/make_perf_docs.py --list                    # every job, its command and its quick command

One regeneration, one commit: the commit is read once, at the start, and stamped on every file; the
tree must be clean (``git status`` shows no change outside the generated files themselves), else the
script refuses (``--allow-dirty`` runs anyway and stamps "+ uncommitted changes" on every file, with
a warning); HEAD must not move during the run.  Every job writes into a staging folder first; only
when every job succeeded are the files moved into docs/ together.  A job that fails (non-zero exit:
a benchmark case that raised, a run that failed; the benchmarks exit 1 when any of their cases
failed) fails the regeneration: the script names it, prints the end of its stderr, exits 1, and
docs/ is left as it was (the staging folder is kept for a look).

Each file starts with what was run and where: the command, the date, the commit, the CPU model and
core count, and the load average before and after.  A script with a ``--markdown`` option writes its
own table; the output of the others is kept verbatim in a code block.  Nothing in docs/perf is typed by
hand: to change a number, rerun its benchmark.  ``bench_vs_phantom*`` need Phantom's EOS loop
(../shared/phantom_driver, built outside the project; ``--driver`` or ``$PHANTOM_EOS_DRIVER``): without
one the script refuses before running anything (``--no-phantom`` leaves those two files as they are,
saying so); ``--quick`` skips them.  ``validation`` needs ``../shared`` (or ``$PHANTOM_EOS_SHARED``):
a page made without it fails the regeneration, except in ``--quick``.  Run on a quiet machine; the jobs
run one at a time.  ``--list`` adds up how long the files now in docs/ took to make (their stamps say).
"""
from __future__ import annotations

import argparse
import os
import platform
import re
import shutil
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
OUT = ROOT / "docs" / "perf"
QUICK_OUT = HERE / "results" / "perf-quick"
#: the generated files: a change to them alone does not make the tree dirty
GENERATED = ("docs/perf/", "docs/validation.md")


@dataclass(frozen=True)
class Job:
    """One generated file: ``script`` (relative to the project root) run with ``args`` (``quick`` under
    ``--quick``: tiny sizes, a smoke test, never published).  ``markdown``: the script prints Markdown
    itself (else its output goes in a code block); ``target``: the file it makes, relative to the root
    (default docs/perf/NAME.md); ``writes_file``: the script writes the file itself (``--out FILE``)."""

    script: str
    args: tuple = ()
    quick: tuple = ()
    markdown: bool = False
    needs_driver: bool = False
    target: str = ""
    writes_file: bool = False


#: ``{tmp}`` in an argument is a fresh temporary folder of the job
JOBS: dict[str, Job] = {
    "bench_vs_phantom": Job("benchmarks/bench_vs_phantom.py", ("--n", "1000000", "--markdown"),
                            ("--n", "2000", "--ieos", "2", "--sets", "1", "--reps", "1", "--markdown"),
                            markdown=True, needs_driver=True),
    "bench_vs_phantom_1e7": Job("benchmarks/bench_vs_phantom.py", ("--n", "10000000", "--ieos", "1", "2", "3", "6", "8",
                                                                   "9", "12", "13", "14", "20", "21", "22", "23", "25",
                                                                   "--sets", "3", "--reps", "3", "--sets-for", "20=1",
                                                                   "--markdown"),
                                ("--n", "2000", "--ieos", "3", "--sets", "1", "--reps", "1", "--markdown"),
                                markdown=True, needs_driver=True),
    "bench_startup": Job("benchmarks/bench_startup.py", ("--markdown",), ("--repeats", "1", "--ieos", "2",
                                                                          "--markdown"), markdown=True),
    "bench_eos": Job("benchmarks/bench_eos.py", ("--n", "1000000"), ("--n", "200", "--repeat", "1")),
    "bench_scale": Job("benchmarks/bench_scale.py", ("--n", "1000000", "10000000", "50000000", "100000000", "--repeats", "2",
                                                     "--repeats-small", "7", "--seconds", "150", "--markdown"),
                       ("--n", "20000", "--repeats", "1", "--dir", "{tmp}", "--markdown"), markdown=True),
    "bench_scale_threads": Job("benchmarks/bench_scale.py", ("--n", "100000000", "--ieos", "12", "20", "2",
                                                             "--repeats", "2", "--seconds", "150", "--markdown"),
                               ("--n", "20000", "--ieos", "12", "--repeats", "1", "--dir", "{tmp}", "--markdown"),
                               markdown=True),
    "bench_compute_scale": Job("benchmarks/bench_compute_scale.py", ("--n", "1e6", "1e7", "1e8", "--reps", "3", "--seconds", "20",
                                                                     "--markdown"),
                               ("--n", "1e4", "2e4", "--ieos", "2", "12", "--reps", "1", "--markdown"), markdown=True),
    "bench_compute_faults": Job("benchmarks/bench_compute_scale.py", ("--n", "1e6", "1e7", "--reps", "3", "--no-huge",
                                                                      "--markdown"),
                                ("--n", "1e4", "--ieos", "2", "--reps", "1", "--no-huge", "--markdown"), markdown=True),
    "bench_splash": Job("benchmarks/bench_splash.py", ("--n", "1000000", "10000000", "--markdown"),
                        ("--n", "20000", "--dir", "{tmp}", "--markdown"), markdown=True),
    # the disc's four kinds that stream (a map of 1e8 particles holds sarracen's copy of every particle; the
    # star and the map are drawn at 1e6 and 1e7 by the slow tier, tests/test_plot_figures.py)
    "bench_plot_scale": Job("benchmarks/bench_plot_scale.py", ("--n", "1000000", "10000000", "100000000",
                                                               "--geometry", "disc", "--kind", "profile", "hist",
                                                               "phase", "history", "--markdown"),
                            ("--n", "20000", "--kind", "profile", "map", "--dir", "{tmp}", "--markdown"),
                            markdown=True),
    "bench_batch": Job("benchmarks/bench_batch.py", ("--dumps", "60", "--n", "300000", "--markdown"),
                       ("--dumps", "2", "--n", "2000", "--repeats", "1", "--markdown"), markdown=True),
    "bench_batch_small": Job("benchmarks/bench_batch.py", ("--dumps", "60", "--sample", "star_00000", "--markdown"),
                             ("--dumps", "2", "--sample", "star_00000", "--repeats", "1", "--markdown"),
                             markdown=True),
    "bench_selection": Job("benchmarks/bench_selection.py", ("--n", "10000000", "--markdown"),
                           ("--n", "20000", "--dir", "{tmp}", "--markdown"), markdown=True),
    "bench_idealplusrad": Job("benchmarks/bench_idealplusrad.py", ("--n", "1000000",),
                              ("--n", "2000", "--numpy-n", "1000", "--repeat", "1", "--rtol", "1e-12")),
    "bench_gasradrec": Job("benchmarks/bench_gasradrec.py", ("--n", "100000",),
                           ("--n", "1000", "--repeat", "1", "--rtol", "1e-12")),
    "bench_helmholtz": Job("benchmarks/bench_helmholtz.py", ("--no-plot",), ("--n", "500", "--no-plot")),
    "bench_mesa": Job("benchmarks/bench_mesa.py", (), ("--n", "500", "--refine", "1", "2")),
    "bench_tabulated_small": Job("benchmarks/bench_tabulated_small.py", (), ("--n", "500", "--kernel-n", "1000")),
    "bench_suite": Job("benchmarks/bench_suite.py", ("--markdown",),
                       ("--select", "tests/test_kernel_warmup.py::test_slow_marker_is_registered", "--markdown"),
                       markdown=True),
    "bench_derived": Job("benchmarks/bench_derived.py", ("--n", "1000000", "10000000", "--markdown"),
                         ("--n", "2000", "--repeat", "1", "--markdown"), markdown=True),
    "validation": Job("docs/make_validation.py", (), (), markdown=True, target="docs/validation.md",
                      writes_file=True),
}


def target(name: str) -> str:
    return JOBS[name].target or f"docs/perf/{name}.md"


def last_duration(name: str, root: Path = ROOT) -> float | None:
    """Seconds the job took when its file in docs/ was made (its stamp's "N s in all"), or None."""
    f = root / target(name)
    m = re.search(r"; (\d+) s in all", f.read_text()[:2000]) if f.is_file() else None
    return float(m.group(1)) if m else None


def _cpu() -> str:
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or platform.machine()


def _git(root: Path, *args: str) -> str:
    return subprocess.run(["git", "-C", str(root), *args], capture_output=True, text=True, check=True).stdout


def head_commit(root: Path = ROOT) -> str:
    try:
        return _git(root, "rev-parse", "--short", "HEAD").strip()
    except (OSError, subprocess.CalledProcessError):
        return "unknown"


def dirty_files(root: Path = ROOT) -> list[str]:
    """Paths ``git status`` reports changed or untracked (not ignored), outside the generated files;
    ``["(not a git checkout)"]`` where git cannot tell."""
    try:
        out = _git(root, "status", "--porcelain", "--untracked-files=all")
    except (OSError, subprocess.CalledProcessError):
        return ["(not a git checkout)"]
    paths = [line[3:].split(" -> ")[-1].strip('"') for line in out.splitlines() if line.strip()]
    return [p for p in paths if not p.startswith(GENERATED)]


def published_commits(root: Path = ROOT) -> dict[str, list[str]]:
    """{commit: [files]} of the generated files as they are in docs/ (read from their stamps)."""
    found: dict[str, list[str]] = {}
    files = sorted((root / "docs" / "perf").glob("*.md")) + [root / "docs" / "validation.md"]
    for f in files:
        if not f.is_file():
            continue
        text = f.read_text()[:2000]
        m = re.search(r"at commit `([^`]+)`", text) or re.search(r"\(commit ([^)]+)\)", text)
        found.setdefault(m.group(1) if m else "(no stamp)", []).append(str(f.relative_to(root)))
    return found


def job_env(root: Path) -> dict:
    """The environment of a job: this one with ``root`` first on PYTHONPATH, so that every benchmark
    imports the package of the checkout being regenerated (the one stamped on the files), not an
    installed copy of another checkout (an editable install points wherever it was made)."""
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join([str(root), *filter(None, [env.get("PYTHONPATH")])])
    return env


def run_job(name: str, job: Job, staged: Path, stamp: str, driver: str | None, quick: bool) -> str | None:
    """Run one job and write its file to ``staged``; None when it succeeded, else why it failed."""
    args = list(job.quick if quick else job.args)
    with tempfile.TemporaryDirectory(prefix=f"perf-{name}-") as tmp:
        args = [a.replace("{tmp}", tmp) for a in args]
        shown = " ".join(["python", job.script, *args]).replace(tmp, "TMP")
        if job.needs_driver:
            args += ["--driver", str(driver)]
        if job.writes_file:
            args += ["--out", str(staged), "--commit", stamp]
        load0 = os.getloadavg()
        t0 = time.time()
        print(f"{name}: {shown}", file=sys.stderr, flush=True)
        res = subprocess.run([sys.executable, str(ROOT / job.script), *args], capture_output=True, text=True,
                             cwd=ROOT, env=job_env(ROOT))
        load1 = os.getloadavg()
    if res.returncode != 0:
        return f"exit {res.returncode}\n{res.stderr[-2000:]}"
    if job.writes_file:
        if not staged.is_file():
            return f"wrote no {staged.name}"
        if not quick and "Reference data absent" in staged.read_text():
            return ("made without ../shared (Phantom's reference grids and dumps): its first table would be "
                    "missing; put ../shared beside the project or set $PHANTOM_EOS_SHARED")
        print(f"{name}: staged ({time.time() - t0:.0f} s)", file=sys.stderr, flush=True)
        return None
    head = (f"*`{shown}`, run {time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime(t0))} at commit `{stamp}` "
            f"on {_cpu()} ({os.cpu_count()} cores, {platform.system()} {platform.release()}), "
            f"load average {load0[0]:.2f} before, {load1[0]:.2f} after; {time.time() - t0:.0f} s in all.*\n\n")
    body = res.stdout.replace(f"{ROOT}/", "").rstrip() + "\n"  # paths relative to the checkout
    if not body.strip():
        return "printed nothing"
    if not job.markdown:
        body = "```text\n" + body + "```\n"
    staged.write_text(head + body)
    print(f"{name}: staged ({time.time() - t0:.0f} s)", file=sys.stderr, flush=True)
    return None


def regenerate(names: list[str], *, quick: bool = False, out: Path | None = None, driver: str | None = None,
               allow_dirty: bool = False, root: Path = ROOT) -> int:
    """Run ``names`` (in JOBS order) into a staging folder, then move every file into place together.
    ``out``: write there (flat, NAME.md and validation.md) instead of docs/.  Returns the exit status."""
    publish = out is None
    dest_of = {n: (root / target(n)) if publish else (out / Path(target(n)).name) for n in names}
    dirty = dirty_files(root)
    commit = head_commit(root)
    stamp = commit
    if dirty:
        listed = ", ".join(dirty[:8]) + (" ..." if len(dirty) > 8 else "")
        if publish and not allow_dirty and not quick:
            print(f"make_perf_docs: refusing: the tree has uncommitted changes ({listed}); the figures would be "
                  f"stamped with commit {commit} but made from other code. Commit first, or --allow-dirty.",
                  file=sys.stderr)
            return 2
        stamp = f"{commit} + uncommitted changes"
        print(f"make_perf_docs: WARNING: uncommitted changes ({listed}): every file is stamped '{stamp}'",
              file=sys.stderr)
    staging_root = (out if out is not None else root / "benchmarks" / "results")
    staging_root.mkdir(parents=True, exist_ok=True)
    staging = Path(tempfile.mkdtemp(prefix=".staging-", dir=staging_root))
    failed: dict[str, str] = {}
    t0 = time.time()
    for n in names:
        why = run_job(n, JOBS[n], staging / Path(target(n)).name, stamp, driver, quick)
        if why is not None:
            failed[n] = why
            print(f"{n}: FAILED: {why}", file=sys.stderr, flush=True)
    if head_commit(root) != commit or (dirty_files(root) and not dirty):
        failed["(the tree)"] = f"HEAD or the working tree changed during the run (started at {commit})"
    if failed:
        print(f"make_perf_docs: FAILED: {', '.join(failed)}; nothing written to "
              f"{'docs/' if publish else out}; the files that were made are in {staging}", file=sys.stderr)
        return 1
    for n in names:
        dest_of[n].parent.mkdir(parents=True, exist_ok=True)
        os.replace(staging / Path(target(n)).name, dest_of[n])
    shutil.rmtree(staging, ignore_errors=True)
    where = "docs/" if publish else str(out)
    print(f"make_perf_docs: {len(names)} file(s) written to {where} at commit {stamp} in {time.time() - t0:.0f} s",
          file=sys.stderr)
    if publish:
        commits = published_commits(root)
        if len(commits) > 1:
            print("make_perf_docs: WARNING: the generated docs now come from more than one commit: "
                  + "; ".join(f"{c}: {len(f)} file(s)" for c, f in commits.items())
                  + ". Run `python benchmarks/make_perf_docs.py --driver PATH` (everything) to regenerate them "
                  "at one commit.", file=sys.stderr)
    return 0


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("names", nargs="*", help="jobs to run (default: all); --list shows them")
    ap.add_argument("--driver", default=os.environ.get("PHANTOM_EOS_DRIVER"),
                    help="Phantom's EOS loop for bench_vs_phantom* (default $PHANTOM_EOS_DRIVER)")
    ap.add_argument("--no-phantom", action="store_true",
                    help="leave out bench_vs_phantom* (their files stay as they are)")
    ap.add_argument("--quick", action="store_true",
                    help="tiny sizes, a smoke test of every job; written to --out (default "
                         "benchmarks/results/perf-quick), never to docs/")
    ap.add_argument("--out", type=Path, default=None, help="write the files to this folder instead of docs/")
    ap.add_argument("--allow-dirty", action="store_true", help="run with uncommitted changes (stamped as such)")
    ap.add_argument("--list", action="store_true", help="every job, its command and its --quick command")
    a = ap.parse_args(argv)
    if a.list:
        total = 0.0
        for name, job in JOBS.items():
            took = last_duration(name)
            total += took or 0.0
            print(f"{name:22} {target(name):34} python {job.script} {' '.join(job.args)}"
                  + (f"   (last run: {took:.0f} s)" if took is not None else ""))
            print(f"{'':22} {'  --quick:':34} python {job.script} {' '.join(job.quick)}")
        print(f"the last runs of the files in docs/ took {total / 60:.0f} min in all (their stamps)")
        return
    unknown = [n for n in a.names if n not in JOBS]
    if unknown:
        ap.error(f"unknown job(s) {', '.join(unknown)}; --list shows them")
    names = [n for n in JOBS if n in a.names] if a.names else list(JOBS)
    has_driver = bool(a.driver) and Path(a.driver).is_file()
    phantom = [n for n in names if JOBS[n].needs_driver]
    if phantom and not has_driver:
        if a.quick or a.no_phantom:
            print(f"make_perf_docs: {', '.join(phantom)} left out (no Phantom driver"
                  f"{'' if a.quick else '; --no-phantom'}): their files stay as they are", file=sys.stderr)
            names = [n for n in names if n not in phantom]
        else:
            ap.error(f"{', '.join(phantom)} need Phantom's EOS loop: build ../shared/phantom_driver (its build.sh, "
                     f"outside the project) and give --driver PATH (or $PHANTOM_EOS_DRIVER), or --no-phantom")
    elif a.no_phantom:
        names = [n for n in names if n not in phantom]
    if not names:
        ap.error("nothing to run")
    out = a.out if a.out is not None else (QUICK_OUT if a.quick else None)
    sys.exit(regenerate(names, quick=a.quick, out=out, driver=a.driver, allow_dirty=a.allow_dirty))


if __name__ == "__main__":
    main()
