"""`hetcov fmus ...`: the agent FMUs (build; more actions can be added as sub-subcommands)."""

from pathlib import Path

from hetcov.contracts import KINDS


def _build(args):
    # loaded when the command runs: see hetcov.commands
    from ..fmus.build import build_fmus

    for kind, path in build_fmus(args.out).items():
        print(f"{kind:18s} {path}")
    return 0


def _export_ssp(args):
    # loaded when the command runs: see hetcov.commands
    from ..agents.ssp import export_kind

    print(export_kind(args.kind, args.out, step=args.step, force=args.force))
    return 0


def register(subparsers):
    parser = subparsers.add_parser("fmus", help="build our agent FMUs from their C sources, or inspect any FMU",
                                   description="Build and inspect the hetcov agent FMUs.")
    actions = parser.add_subparsers(dest="fmus_action", metavar="ACTION")
    build = actions.add_parser("build", help="compile single_integrator.fmu, double_integrator.fmu, unicycle.fmu",
                               description="Compile the three agent FMUs with the system C compiler "
                                           "(FMI headers from the installed fmpy).")
    build.add_argument("--out", type=Path, default=Path("build/fmus"), metavar="DIR",
                       help="output directory (default: build/fmus)")
    build.set_defaults(func=_build)
    ssp = actions.add_parser("export-ssp", help="write a kind's controller and plant FMUs as an SSP package",
                             description="Write KIND's controller FMU and plant FMU, connected, as an SSP "
                                         "1.0 package (.ssp) that hetcov (agents.N.ssp) and other SSP "
                                         "tools such as libcosim run (docs/systems.md).")
    ssp.add_argument("kind", choices=KINDS, metavar="KIND", help=f"one of {', '.join(KINDS)}")
    ssp.add_argument("--out", type=Path, required=True, metavar="FILE", help="the .ssp file to write")
    ssp.add_argument("--step", type=float, default=0.01, metavar="S",
                     help="the fixed step written for libcosim (OSP annotation), s (default 0.01)")
    ssp.add_argument("--force", action="store_true", help="replace FILE if it exists")
    ssp.set_defaults(func=_export_ssp)
    # loaded when the command runs: see hetcov.commands
    from hetcov.agents.inspect import add_inspect_parser
    add_inspect_parser(actions)

    def _help(args):
        parser.print_help()
        return 2

    parser.set_defaults(func=_help)
    return parser
