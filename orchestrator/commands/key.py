"""`hetcov key FILE`: make a run key file (mode 0600) to share with agents on other machines."""

from pathlib import Path


def register(sub):
    p = sub.add_parser("key", help="make a run key file (0600) for distributed runs")
    p.add_argument("file", type=Path, help="the key file to create (an existing file is never overwritten)")
    p.set_defaults(func=main)


def main(args):
    # loaded when the command runs: see hetcov.commands
    from hetcov.agents.keys import write_key_file

    write_key_file(args.file)
    print(f"run key written to {args.file} (mode 0600): copy it to the agents' machines, then "
          f"--set transport.key_file={args.file} on the master and --key-file on each agent")
    return 0
