"""The ``jettison`` command line."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np

from service.problems import ScenarioError
from service.validation import load

USAGE_ERROR = 2


def cmd_validate(args: argparse.Namespace) -> int:
    if args.schema:
        from service.scenario import Scenario
        print(json.dumps(Scenario.model_json_schema(), indent=1))
        return 0
    if not args.scenario:
        print("jettison validate: give a SCENARIO or --schema", file=sys.stderr)
        return USAGE_ERROR
    sc = load(args.scenario)
    print(f"{args.scenario}: valid scenario {sc.name!r}: {len(sc.bodies)} bodies, {len(sc.joints)} joints,"
          f" {len(sc.forces)} force elements, {len(sc.clearance)} clearance pairs")
    return 0


def cmd_simulate(args: argparse.Namespace) -> int:
    from core.simulate import simulate
    from service import parquet
    from service.compile import compile_scenario
    from service.results import history_columns, sample_columns, scenario_meta

    sc = load(args.scenario)
    model, params = compile_scenario(sc, batch=1)
    res = simulate(model, params, history_samples=[0])
    out = Path(args.out)
    meta = scenario_meta(sc, campaign_id=f"simulate-{sc.name}")
    ids = np.array([0])
    cols, units = sample_columns(res, model, ids, sc.criteria.min_clearance)
    parquet.write(out / "samples.parquet", parquet.table(cols, units, meta))
    hcols, hunits = history_columns(res, model, ids)
    parquet.write(out / "histories.parquet", parquet.table(hcols, hunits, meta))
    print(f"nominal run of {sc.name!r}: status {cols['status'][0]}"
          + (f" ({cols['error'][0]})" if cols["error"][0] else ""))
    for key, value in cols.items():
        if key in ("sample", "status", "error", "warnings"):
            continue
        v = value[0]
        text = "null" if v is None or (isinstance(v, float) and np.isnan(v)) else (
            f"{v:.6g}" if isinstance(v, (float, np.floating)) else str(v))
        print(f"  {key:<44} {text} {units.get(key, '')}".rstrip())
    for w in cols["warnings"][0]:
        print(f"  warning: {w}")
    print(f"wrote {out / 'samples.parquet'} and {out / 'histories.parquet'}")
    return 0


def cmd_examples(args: argparse.Namespace) -> int:
    import examples
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    for name in examples.names():
        (out / name).write_text(examples.path(name).read_text())
        print(out / name)
    return 0


def parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="jettison", description="Monte-Carlo stage-separation analysis")
    sub = p.add_subparsers(dest="command", required=True)
    v = sub.add_parser("validate", help="check a scenario and list every problem")
    v.add_argument("scenario", nargs="?")
    v.add_argument("--schema", action="store_true", help="print the scenario JSON Schema")
    v.set_defaults(fn=cmd_validate)
    s = sub.add_parser("simulate", help="run the nominal case and write samples and histories")
    s.add_argument("scenario")
    s.add_argument("--out", required=True)
    s.set_defaults(fn=cmd_simulate)
    e = sub.add_parser("examples", help="write the bundled example scenarios")
    e.add_argument("--out", default="examples")
    e.set_defaults(fn=cmd_examples)
    return p


def main(argv: list[str] | None = None) -> int:
    args = parser().parse_args(argv)
    try:
        return args.fn(args)
    except ScenarioError as exc:
        print(f"{getattr(args, 'scenario', '')}: {exc}", file=sys.stderr)
        return USAGE_ERROR


if __name__ == "__main__":
    sys.exit(main())
