"""The ``jettison`` command line."""

from __future__ import annotations

import argparse
import json
import os
import re
import sys
from pathlib import Path

from core import __version__ as VERSION
from jettison import headline
from scenario.problems import ScenarioError, Unreadable
from service.settings import SettingsError

# commands import what they need when they run: `jettison --help` and the client commands stay
# light (no engine, no dask: tests/test_layers.py)

USAGE_ERROR = 2


def load(path: str, samples: int | None = None, seed: int | None = None):
    """The scenario at ``path`` (its sample count and seed replaced where given) within the limits
    the service would apply (``JETTISON_MAX_*``)."""
    from scenario.validation import load as load_scenario
    from service.settings import Settings
    return load_scenario(path, samples=samples, seed=seed, **Settings.from_env().limits())


class UsageError(Exception):
    """A command line the command cannot act on (exit 2), said in one line."""


def out_dir(path: str | Path, option: str = "--out") -> Path:
    """The output folder, made if need be, or a :class:`UsageError` naming the option."""
    folder = Path(path)
    try:
        folder.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise UsageError(f"{option} {path}: {exc.strerror or 'cannot be made'}") from None
    if not os.access(folder, os.W_OK | os.X_OK):
        raise UsageError(f"{option} {path}: not writable")
    return folder


def campaign_id(text: str) -> str:
    """A campaign id as the service gives them (32 hexadecimal characters), else :class:`UsageError`."""
    if not re.fullmatch(r"[0-9a-f]{32}", text):
        raise UsageError(f"{text!r} is not a campaign id (32 hexadecimal characters, as submit prints)")
    return text


def plural(n: int, word: str, words: str | None = None) -> str:
    return f"{n} {word}" if n == 1 else f"{n} {words or word + 's'}"


def cmd_validate(args: argparse.Namespace) -> int:
    if args.schema:
        from scenario.schema import Scenario
        print(json.dumps(Scenario.model_json_schema(), indent=1))
        return 0
    if not args.scenario:
        print("jettison validate: give a SCENARIO or --schema", file=sys.stderr)
        return USAGE_ERROR
    sc = load(args.scenario)
    print(f"{args.scenario}: valid scenario {sc.name!r}: {plural(len(sc.bodies), 'body', 'bodies')},"
          f" {plural(len(sc.joints), 'joint')}, {plural(len(sc.forces), 'force element')},"
          f" {plural(len(sc.clearance), 'clearance pair')}")
    return 0


def cmd_simulate(args: argparse.Namespace) -> int:
    from jettison.analysis import simulate

    sc = load(args.scenario)
    out_dir(args.out)
    nominal = simulate(sc)
    written = nominal.write(args.out)
    row = nominal.samples.to_pylist()[0]
    units = json.loads(nominal.samples.schema.metadata[b"units"])
    print(f"nominal run of {nominal.scenario.name!r}: status {row['status']}" + (f" ({row['error']})" if row["error"] else ""))
    for key, v in row.items():
        if key in ("sample", "status", "error", "warnings"):
            continue
        text = "null" if v is None or v != v else (f"{v:.6g}" if isinstance(v, float) else str(v))
        print(f"  {key:<44} {text} {units.get(key, '')}".rstrip())
    for w in row["warnings"]:
        print(f"  warning: {w}")
    print(f"wrote {written[0]} and {written[1]}")
    if args.plot:
        from campaign.report import plot_histories
        for path in plot_histories(Path(args.out)):
            print(f"wrote {path}")
    return 0


def _comparison_out(sc, measured, comparison, out: Path, label: str) -> list[Path]:
    """comparison.parquet and one overlay figure per channel in ``out``."""
    from campaign import figures, parquet
    from campaign.columns import scenario_meta

    units = {"channel": "", "n": "", "rms_error": "", "max_abs_error": "", "nrmse": ""}
    written = [parquet.write(out / "comparison.parquet",
                             parquet.table(comparison.rows, units, scenario_meta(sc, f"compare-{sc.name}")))]
    for name, values in measured.channels.items():
        fig = figures.overlay(name, "", measured.t, values, comparison.model[name], label)
        path = out / f"comparison_{name}.png"
        fig.savefig(path)
        written.append(path)
    for i, name in enumerate(comparison.rows["channel"]):
        print(f"  {name:<36} n {comparison.rows['n'][i]:<5} rms {comparison.rows['rms_error'][i]:.6g}"
              f"  max {comparison.rows['max_abs_error'][i]:.6g}  nrmse {comparison.rows['nrmse'][i]:.4g}")
    return written


def cmd_compare(args: argparse.Namespace) -> int:
    from campaign.correlation import compare, read_measured

    sc = load(args.scenario)
    measured = read_measured(args.measured)
    out = out_dir(args.out)
    print(f"nominal run of {sc.name!r} against {len(measured.channels)} measured channels, {len(measured.t)} times")
    for path in _comparison_out(sc, measured, compare(sc, measured), out, "nominal"):
        print(f"wrote {path}")
    return 0


def cmd_calibrate(args: argparse.Namespace) -> int:
    from campaign import parquet
    from campaign.columns import scenario_meta
    from campaign.correlation import calibrate, compare, read_measured
    from scenario.yamldoc import dump

    sc = load(args.scenario)
    measured = read_measured(args.measured)
    out = out_dir(args.out)
    cal = calibrate(sc, measured, args.param)
    units = {"parameter": "", "nominal": "", "fitted": "", "std_error": "", "unit": ""}
    meta = scenario_meta(sc, f"calibrate-{sc.name}")
    paths = [parquet.write(out / "calibration.parquet", parquet.table(cal.rows, units, meta))]
    scenario_path = out / f"{Path(args.scenario).stem}_calibrated.yaml"
    scenario_path.write_text(dump(cal.document))
    paths.append(scenario_path)
    print(f"calibration of {sc.name!r}: {len(args.param)} parameters to {len(measured.channels)} channels")
    for i, name in enumerate(cal.rows["parameter"]):
        print(f"  {name:<44} {cal.rows['nominal'][i]:.8g} -> {cal.rows['fitted'][i]:.8g}"
              f" +- {cal.rows['std_error'][i]:.3g} {cal.rows['unit'][i]}".rstrip())
    paths += _comparison_out(cal.scenario, measured, compare(cal.scenario, measured), out, "calibrated")
    for path in paths:
        print(f"wrote {path}")
    return 0


def cmd_report(args: argparse.Namespace) -> int:
    from campaign.folder import TABLES
    from campaign.parquet import unfinished
    from campaign.report import build
    folder = Path(args.dir)
    if (why := unfinished(folder, TABLES)) is not None:
        raise UsageError(why)
    path = build(folder)
    print(f"wrote {path} and {len(list((folder / 'report').glob('*.png')))} figures in {folder / 'report'}")
    return 0


def cmd_run(args: argparse.Namespace) -> int:
    from campaign.folder import tables_of
    from jettison.analysis import run
    from jettison.progress import Bar

    sc = load(args.scenario, args.samples, args.seed)
    out_dir(args.out or f"out/{sc.name}")
    done = run(sc, args.out, scheduler=args.scheduler, workers=args.workers, chunk_size=args.chunk_size,
               ci_width=args.ci_width, on_progress=Bar())
    print(headline.text(sc.name, done.headline))
    print(f"wrote {', '.join(t + '.parquet' for t in tables_of(sc.model_dump()))} in {done.folder}")
    log_file = done.folder / "jettison.log"
    if log_file.exists() and log_file.stat().st_size:
        print(f"dask's messages of the run (recovered faults included) are in {log_file}")
    return 0


def cmd_warmup(args: argparse.Namespace) -> int:
    from core.fused.cache import cache_dir
    from jettison.analysis import warm
    fresh = warm(force=True)
    print(f"simulation kernel {'compiled' if fresh else 'already compiled'}; cached in {cache_dir()}")
    return 0


def cmd_serve(args: argparse.Namespace) -> int:
    import uvicorn

    from api.app import create_app
    from service.settings import Settings
    settings = Settings.from_env()
    for line in serve_banner(settings, args.host, args.port):
        print(line, file=sys.stderr, flush=True)
    from jettison.serving import protocol, rate_limit_logs
    rate_limit_logs()
    uvicorn.run(create_app(settings), host=args.host, port=args.port, log_level="warning",
                http=protocol(settings.read_timeout, settings.max_connections), backlog=ACCEPT_BURST)
    return 0


# asyncio accepts up to the listen backlog of connections at one readiness event before any of
# them is handed to the protocol (which enforces the connection cap): uvicorn's 2048 let a burst
# of clients take every descriptor before the cap could close one
ACCEPT_BURST = 32


def serve_banner(settings, host: str, port: int) -> list[str]:
    """What ``serve`` says as it starts: where it listens, keeps its data, runs, and who may call it."""
    where = f"[{host}]" if ":" in host else host
    cluster = (f"the dask scheduler at {settings.scheduler}" if settings.scheduler else
               f"a local dask cluster of {settings.workers or os.cpu_count() or 1} worker processes on 127.0.0.1")
    token = ("set (JETTISON_API_TOKEN): every route but /healthz, /docs and /openapi.json needs it"
             if settings.api_token else "not set: anyone who reaches the port can submit and delete campaigns")
    return [f"jettison serve {VERSION}: http://{where}:{port} (API docs at /docs)",
            f"  data folder  {Path(settings.data_dir).resolve()} (jettison.sqlite, campaigns/)",
            f"  workers      {cluster}",
            f"  token        {token}"]


def _client(args: argparse.Namespace):
    from service.client import Client
    return Client(args.server)


def _bar_of(status: dict):
    from campaign.progress import Progress
    p = status["progress"]
    return Progress(total=p["total"], done=p["done"], failed=p["failed"])


def cmd_submit(args: argparse.Namespace) -> int:
    from scenario.validation import load_document
    doc = load_document(args.scenario)
    with _client(args) as client:
        acc = client.submit(doc, args.idempotency_key, samples=args.samples, seed=args.seed)
        print(f"campaign {acc['id']} {acc['status']}: {client.server}{acc['links']['self']}")
        return _watch(client, acc["id"]) if args.wait else 0


def _watch(client, cid: str) -> int:
    from jettison.progress import Bar
    bar = Bar()
    st = client.wait(cid, on_status=lambda s: bar(_bar_of(s)))
    print(f"campaign {cid} {st['status']}" + (f": {st['error']}" if st.get("error") else ""))
    return 0 if st["status"] == "succeeded" else 1


def cmd_status(args: argparse.Namespace) -> int:
    with _client(args) as client:
        if args.watch:
            return _watch(client, campaign_id(args.id))
        st = client.status(campaign_id(args.id))
    p = st["progress"]
    print(f"campaign {st['id']} {st['name']!r}: {st['status']}, {p['done']}/{p['total']} samples, {p['failed']} failed"
          + (f": {st['error']}" if st.get("error") else ""))
    if st.get("headline"):
        print(headline.text(st["name"], st["headline"]))
    return 0


def cmd_download(args: argparse.Namespace) -> int:
    with _client(args) as client:
        for path in client.download(campaign_id(args.id), args.out or f"out/{args.id}"):
            print(path)
    return 0


def cmd_cancel(args: argparse.Namespace) -> int:
    with _client(args) as client:
        st = client.cancel(campaign_id(args.id))
    print(f"campaign {st['id']}: {st['status']}" + (" (stops at its next chunk)" if st["status"] == "running" else ""))
    return 0


def cmd_examples(args: argparse.Namespace) -> int:
    from jettison import examples
    if args.list:
        names = examples.names()
        width = max(len(n) for n in names)
        for name in names:
            print(f"{name:<{width}}  {examples.summary(name)}")
        return 0
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    for name in examples.files():
        (out / name).write_text(examples.path(name).read_text())
        print(out / name)
    return 0


def width(text: str) -> float:
    """An interval's width: a number in (0, 1] (nan and inf are not)."""
    try:
        value = float(text)
    except ValueError:
        value = float("nan")
    if not 0.0 < value <= 1.0:
        raise argparse.ArgumentTypeError(f"must be a number in (0, 1], got {text}")
    return value


def positive(text: str) -> int:
    value = int(text)
    if value < 1:
        raise argparse.ArgumentTypeError(f"must be a positive integer, got {text}")
    return value


def parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="jettison", description="Monte-Carlo stage-separation analysis")
    p.add_argument("--version", action="version", version=f"jettison {VERSION}")
    sub = p.add_subparsers(dest="command", required=True)
    v = sub.add_parser("validate", help="check a scenario and list every problem")
    v.add_argument("scenario", nargs="?")
    v.add_argument("--schema", action="store_true", help="print the scenario JSON Schema")
    v.set_defaults(fn=cmd_validate)
    s = sub.add_parser("simulate", help="run the nominal case and write samples and histories")
    s.add_argument("scenario")
    s.add_argument("--out", required=True)
    s.add_argument("--plot", action="store_true", help="also draw the nominal time histories (PNG)")
    s.set_defaults(fn=cmd_simulate)
    cp = sub.add_parser("compare", help="the nominal run against measured channels (CSV or Parquet)")
    cp.add_argument("scenario")
    cp.add_argument("measured")
    cp.add_argument("--out", required=True)
    cp.set_defaults(fn=cmd_compare)
    ca = sub.add_parser("calibrate", help="least-squares fit of scenario scalars to measured channels")
    ca.add_argument("scenario")
    ca.add_argument("measured")
    ca.add_argument("--param", action="append", default=[], help="a numeric scalar's path (SPEC 7); repeat it")
    ca.add_argument("--out", required=True)
    ca.set_defaults(fn=cmd_calibrate)
    rp = sub.add_parser("report", help="draw a finished campaign's figures and a self-contained report.html")
    rp.add_argument("dir")
    rp.set_defaults(fn=cmd_report)
    r = sub.add_parser("run", help="run a Monte-Carlo campaign and write its tables")
    r.add_argument("scenario")
    r.add_argument("-n", "--samples", type=int, help="sample count (default: the scenario's sampling.samples)")
    r.add_argument("--seed", type=int, help="seed (default: the scenario's sampling.seed)")
    r.add_argument("--out", help="output directory (default: out/<scenario name>)")
    r.add_argument("--scheduler", help="address of a dask scheduler (default: $JETTISON_SCHEDULER, else a local cluster)")
    r.add_argument("--chunk-size", type=positive, default=1024,
                   help="samples per task at most (default 1024; fewer where a chunk would hold over"
                        " JETTISON_CHUNK_MEMORY bytes, 256 MiB)")
    r.add_argument("--workers", type=positive, help="local cluster worker processes (default: one per core)")
    r.add_argument("--ci-width", type=width, help="stop once the 95%% interval on P(recontact) is narrower than this")
    r.set_defaults(fn=cmd_run)
    sv = sub.add_parser("serve", help="run the REST service (settings from JETTISON_* variables)")
    sv.add_argument("--host", default="127.0.0.1")
    sv.add_argument("--port", type=int, default=8000)
    sv.set_defaults(fn=cmd_serve)
    server_help = "service URL (default: $JETTISON_SERVER, else http://127.0.0.1:8000)"
    sb = sub.add_parser("submit", help="queue a campaign on a server")
    sb.add_argument("scenario")
    sb.add_argument("--server", help=server_help)
    sb.add_argument("-n", "--samples", type=int, help="sample count (default: the scenario's sampling.samples)")
    sb.add_argument("--seed", type=int, help="seed (default: the scenario's sampling.seed)")
    sb.add_argument("--wait", action="store_true", help="watch it to the end (exit 1 unless it succeeds)")
    sb.add_argument("--idempotency-key", help="resubmitting with the same key returns the same campaign")
    sb.set_defaults(fn=cmd_submit)

    def with_id(name: str, fn, text: str) -> argparse.ArgumentParser:
        c = sub.add_parser(name, help=text)
        c.add_argument("id")
        c.add_argument("--server", help=server_help)
        c.set_defaults(fn=fn)
        return c

    with_id("status", cmd_status, "a campaign's status and progress").add_argument(
        "--watch", action="store_true", help="a progress bar until it finishes")
    with_id("download", cmd_download, "download a finished campaign's tables and its report.html").add_argument(
        "--out", help="directory (default out/<id>)")
    with_id("cancel", cmd_cancel, "cancel a campaign")
    e = sub.add_parser("examples", help="write the bundled example scenarios (--list: name them)")
    e.add_argument("--out", default="examples")
    e.add_argument("--list", action="store_true", help="list them with a line each, write nothing")
    e.set_defaults(fn=cmd_examples)
    w = sub.add_parser("warmup", help="compile the simulation kernel into its cache now (once per installation)")
    w.set_defaults(fn=cmd_warmup)
    return p


def main(argv: list[str] | None = None) -> int:
    args = parser().parse_args(argv)
    try:
        return args.fn(args)
    except (Unreadable, UsageError, SettingsError) as exc:
        print(f"jettison {args.command}: {exc}", file=sys.stderr)
        return USAGE_ERROR
    except ScenarioError as exc:
        print(f"{getattr(args, 'scenario', '')}: {exc}", file=sys.stderr)
        return USAGE_ERROR
    except Exception as exc:
        from service.client import ServiceError
        if isinstance(exc, ServiceError) or type(exc).__module__.startswith("httpx"):
            print(f"jettison {args.command}: {exc}", file=sys.stderr)
            return 1
        raise


if __name__ == "__main__":
    sys.exit(main())
