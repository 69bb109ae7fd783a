"""Where the compiled kernel spends its time, by source file: a sampling profile with perf.

    python bench/kernel_profile.py [--scenario stage_skirt.yaml] [--batch 2000] [--reps 4] [--lines 0]
                                   [--set simulation.dt=5e-4 ...]

Needs Linux ``perf`` and binutils (``nm``, ``objdump``, ``addr2line``). The kernel is compiled
afresh with ``NUMBA_DEBUGINFO=1`` in a temporary cache (2-3 minutes), loaded from it in a run
under ``perf record``, and every sample whose instruction pointer falls in the kernel's code is
mapped back to a source line through the compiled object's debug information. numba attributes
the code of a function inlined into a compiled one (the ``inline="always"`` helpers of ``core.fused.vec`` and of the element
modules) to the file of the compiled function, so the table is by compiled function group:
``stepper.py`` (the loop, the stages' arithmetic, events, metrics), ``forces.py`` (the
right-hand side with its kinematics and force elements), ``constraints.py`` (the CFE solve),
``distance.py`` (clearance).

The profiled binary is not the released one, and its shares are a guide, not a measurement of
the released kernel: with debug information numba marks every compiled function that is not
``inline="always"`` as ``noinline`` and keeps locals on the stack (bounds checks, which it also
turns on, are kept off here with ``NUMBA_BOUNDSCHECK=0``). On stage_skirt with dopri5 the profiled
binary ran at 3,500 samples/s against 6,000 released, 39 % of its time in the dense output's
``fused_weight`` called once per component, which the released build inlines and hoists out of
the loop; numba's line-directives-only mode, which would keep the released code, aborts in LLVM
when the object is emitted. The bench prints both builds' rates on the same batch.

``--lines N`` adds the N source lines with the most samples (a line of an inlined helper carries
its own file's line number under the compiled function's file name: read those with care);
``--set`` changes one scenario field for the run (its path as a dispersion target names it, e.g.
``joints.separation_plane.release.at=0.3``; a YAML value).
"""

from __future__ import annotations

import argparse
import collections
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
MARK = "JETTISON_KERNEL_PROFILE_OUT"
RELEASED = "JETTISON_KERNEL_PROFILE_RELEASED"      # a run of the released build, for its rate only


def _output(*cmd: str) -> str:
    return subprocess.run(cmd, capture_output=True, text=True, check=True).stdout


def _scenario(name: str, changes: list[str]):
    """The bundled example ``name`` with each ``path=value`` of ``changes`` set in its document
    (paths as dispersion targets name them, ``scenario.paths.set_path``)."""
    from jettison import examples
    from scenario import yamldoc
    from scenario.paths import set_path
    from scenario.validation import load_document, validate
    doc = load_document(examples.path(name))
    for change in changes:
        path, value = change.split("=", 1)
        set_path(doc, path, yamldoc.load(value, 1 << 16))
    return validate(doc)


def _inside(args: argparse.Namespace, out: Path) -> None:
    """Run under perf: compile, run the batches, and write the kernel's object and load address."""
    sys.path.insert(0, str(ROOT))
    import numpy as np

    from campaign.sampling import Design
    from core.fused import stepper
    from core.simulate import simulate
    from jettison.analysis import override
    from scenario.compile import compile_scenario

    sc = override(_scenario(args.scenario, args.set), samples=args.batch + 1)
    model, params = compile_scenario(sc, Design.of(sc).inputs(np.arange(1, args.batch + 1)), args.batch)
    simulate(model, params)                       # compiles
    start = time.perf_counter()
    for _ in range(args.reps):
        simulate(model, params)
    rate = args.reps * args.batch / max(time.perf_counter() - start, 1e-9)
    if os.environ.get(RELEASED):
        (out / "released.json").write_text(json.dumps({"rate": rate}))
        return
    lib = next(iter(stepper.run.overloads.values())).library
    obj = out / "kernel.o"
    if not obj.exists():
        # the first run compiles; its object code (a private numba API) is that of the cached
        # kernel, which the profiled run loads as one block of code at a known address
        obj.write_bytes(lib._get_compiled_object())
        return
    syms = [ln.split() for ln in _output("nm", "-S", "--defined-only", str(obj)).splitlines()]
    name, offset = next((s[3], int(s[0], 16)) for s in syms if len(s) == 4 and s[2] == "T")
    base = lib.get_pointer_to_function(name) - offset
    (out / "kernel.json").write_text(json.dumps({"pid": os.getpid(), "base": base, "rate": rate}))


def _report(out: Path, lines: int) -> None:
    info = json.loads((out / "kernel.json").read_text())
    obj = out / "kernel.o"
    rows = [ln.split() for ln in _output("objdump", "-h", str(obj)).splitlines()]
    sizes = {r[1]: int(r[2], 16) for r in rows if len(r) > 2 and r[0].isdigit()}
    section = ".ltext" if sizes.get(".ltext") else ".text"      # numba's large code model on x86-64
    size = sizes[section]
    script = _output("perf", "script", "-i", str(out / "perf.data"), "-F", "pid,ip")
    hits: collections.Counter[int] = collections.Counter()
    total = 0
    for ln in script.splitlines():
        pid, ip = ln.split()
        if int(pid) == info["pid"]:
            total += 1
            off = int(ip, 16) - info["base"]
            if 0 <= off < size:
                hits[off] += 1
    offsets = sorted(hits)
    places = _output("addr2line", "-e", str(obj), "-j", section, *map(hex, offsets)).splitlines()
    by_file: collections.Counter[str] = collections.Counter()
    by_line: collections.Counter[str] = collections.Counter()
    for off, where in zip(offsets, places, strict=True):
        by_file[Path(where.split(":")[0]).name] += hits[off]
        by_line[where.split(" ")[0]] += hits[off]
    inside = sum(hits.values())
    released = json.loads((out / "released.json").read_text())["rate"]
    print(f"kernel rate of the profiled (debug) build under the profiler: {info['rate']:.0f} samples/s, of the"
          f" released build without it: {released:.0f} ({info['rate'] / released:.2f}); {inside} of the process's"
          f" {total} samples in the kernel ({100 * inside / max(total, 1):.0f} %)")
    for name, n in by_file.most_common():
        print(f"{100 * n / inside:5.1f} %  {name}")
    for where, n in by_line.most_common(lines):
        file, _, line = where.rpartition(":")
        text = ""
        if line.isdigit() and Path(file).is_file():
            source = Path(file).read_text().splitlines()
            text = source[int(line) - 1].strip() if 0 < int(line) <= len(source) else ""
        print(f"{100 * n / inside:5.1f} %  {Path(file).name}:{line}  {text[:90]}")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--scenario", default="stage_skirt.yaml")
    ap.add_argument("--batch", type=int, default=2000)
    ap.add_argument("--reps", type=int, default=4)
    ap.add_argument("--lines", type=int, default=0, help="also print the N source lines with the most samples")
    ap.add_argument("--set", action="append", default=[], metavar="PATH=VALUE", help="change one scenario field")
    args = ap.parse_args()
    if os.environ.get(MARK):
        return _inside(args, Path(os.environ[MARK]))
    with tempfile.TemporaryDirectory(prefix="jettison-kernel-profile-") as tmp:
        out = Path(tmp)
        env = {**os.environ, MARK: tmp, "NUMBA_DEBUGINFO": "1", "NUMBA_BOUNDSCHECK": "0", "NUMBA_CACHE_DIR": str(out / "cache")}
        subprocess.run([sys.executable, __file__, *sys.argv[1:], "--reps", "0", "--batch", "10"], env=env, check=True)
        subprocess.run(["perf", "record", "-q", "-F", "1000", "-o", str(out / "perf.data"), sys.executable,
                        __file__, *sys.argv[1:]], env=env, check=True)
        # the released build (the user's cache) on the same batch: how far the profiled one is from it
        subprocess.run([sys.executable, __file__, *sys.argv[1:]], env={**os.environ, MARK: tmp, RELEASED: "1"}, check=True)
        _report(out, args.lines)


if __name__ == "__main__":
    sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
    from bench import record  # --markdown PATH: the results as a docs section
    record.run(main, "Where the kernel's time goes (bench/kernel_profile.py)")
