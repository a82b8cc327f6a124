"""``shipid demo``: the main job on the built-in default (the KCS), one report with figures."""
from __future__ import annotations


def register(subparsers):
    p = subparsers.add_parser("demo", help="run the whole chain on the KCS and write a report",
                              description="Tank records, identification, FMU and autopilot on the KCS.")
    p.add_argument("--out", default="reports/demo", help="output folder (default reports/demo)")
    p.add_argument("--no-noise", action="store_true", help="tank records without sensor noise")
    p.set_defaults(func=run)


def run(args) -> int:
    from shipid.demo import MODEL_FILES, run_demo, saved_model_path
    from shipid_common.files import check_output_folder

    saved = [saved_model_path(method) for method in MODEL_FILES]  # the demo's inputs
    check_output_folder(args.out, saved, names=[f"kcs_{method}.json" for method in MODEL_FILES]
                        + ["report.md", "KCS.fmu"])
    report = run_demo(args.out, noise=not args.no_noise)
    print(report.read_text(encoding="utf-8"))
    print(f"report written to {report}")
    return 0
