"""`perseus`: the one command of the lab's workbench (runs on the lab's PC).

Each sub-command is one module's main(argv): the trajectory tools
(gen_traj.py, push_traj.py, export_run.py, predict.py, analyse_run.py,
flash.py, sim_run.py) and the arm commands of perseus.cli.arm /
perseus.cli.config_cmd. This file only dispatches: the table below is the
list `perseus --help` prints, with every command's examples and exit codes.
"""
import difflib
import importlib
import sys

EXIT_CODES_TOOL = "exit codes: 0 ok; 1 unsafe, refused or failed; 2 bad input; 3 link failed"

# name: (module:function, argv prefix, one-line purpose, examples, needs arguments)
COMMANDS = {
    "gen": ("gen_traj:main", [], "generate a trajectory (preset, angles or maneuver file), check it, write it",
            ["perseus gen --preset push -o push.ptj", "perseus gen --r0 0:30 --duration 2 -o wave.ptj"], True),
    "check": ("gen_traj:main", ["check"], "check a trajectory file against the arm's limits (SAFE/UNSAFE)",
              ["perseus check push.ptj", "perseus check push.ptj --config PERSEUS.CFG --for step"], True),
    "plot": ("perseus.cli.plot_cmd:main", [], "plot a trajectory, or a run log with its plan overlaid (degrees)",
             ["perseus plot push.ptj -o push.png", "perseus plot R00012.csv --plan push.ptj -o run.png"], True),
    "push": ("push_traj:main", [], "upload trajectories to the arm (and run one with --run)",
             ["perseus push push.ptj --host 192.168.1.20 --key-file lab.key",
              "perseus push push.ptj --run --log-out run.csv", "perseus push a.ptj b.ptj --replace"], True),
    "run": ("perseus.cli.arm:run_main", [], "run a stored trajectory and follow it to its end",
            ["perseus run PUSH", "perseus run PUSH --mode step --log-out run.csv"], True),
    "stop": ("perseus.cli.arm:stop_main", [], "stop the arm now (needs no key)", ["perseus stop"], False),
    "status": ("perseus.cli.arm:status_main", [], "the arm's state: chain, joints, last run, store",
               ["perseus status", "perseus status --raw"], False),
    "logs": ("perseus.cli.arm:logs_main", [], "list the run logs on the arm", ["perseus logs"], False),
    "get-log": ("perseus.cli.arm:getlog_main", [], "fetch a run log into a file every tool reads",
                ["perseus get-log R00012 -o R00012.csv", "perseus get-log --from-transcript nc.txt -o R00012.csv"],
                True),
    "watch": ("perseus.cli.watch:main", [], "show the arm live during a run (terminal, or --foxglove)",
              ["perseus watch", "perseus watch --foxglove --ws-port 8765"], False),
    "export": ("export_run:main", [], "a run log as MCAP for Foxglove (with the URDF and a layout)",
               ["perseus export R00012.csv -o run.mcap"], True),
    "predict": ("predict:main", [], "predict what a trajectory does to the floating FSS",
                ["perseus predict push.ptj --scenario float --json"], True),
    "analyse": ("analyse_run:main", [], "measured FSS motion of a run against the prediction",
                ["perseus analyse capture.csv --scenario float"], True),
    "sim": ("sim_run:main", [], "the simulated arm: run a maneuver, or --serve one to practise on",
            ["perseus sim", "perseus sim --serve"], False),
    "flash": ("flash:main", [], "flash a firmware image onto the Due (bossac)",
              ["perseus flash firmware.bin --port /dev/ttyACM0"], True),
    "config": ("perseus.cli.config_cmd:main", [], "check a PERSEUS.CFG as the device would, or write a new one",
               ["perseus config check PERSEUS.CFG", "perseus config new -o PERSEUS.CFG"], True),
}


def usage():
    width = max(len(n) for n in COMMANDS)
    lines = ["usage: perseus COMMAND [ARGS...]   (perseus COMMAND --help: its options, examples, exit codes)",
             "", "The PERSEUS arm's workbench. Commands:"]
    lines += ["  %-*s  %s" % (width, n, c[2]) for n, c in COMMANDS.items()]
    lines += ["", "The arm's address and key: --host HOST[:PORT] --key-file FILE, or $PERSEUS_HOST and "
              "$PERSEUS_KEY_FILE (perseus sim --serve prints them).", EXIT_CODES_TOOL]
    return "\n".join(lines)


def _load(target):
    mod, fn = target.split(":")
    return getattr(importlib.import_module(mod), fn)


def _call(fn, argv):
    try:
        rc = fn(argv)
    except SystemExit as e:   # argparse's --help and usage errors
        rc = e.code if isinstance(e.code, int) else (0 if e.code is None else 2)
    return 0 if rc is None else rc


def main(argv=None):
    try:
        return _main(argv)
    except BrokenPipeError:   # `perseus ... | head`: the reader left, nothing is wrong
        sys.stderr.close()
        return 0


def _main(argv):
    argv = list(sys.argv[1:] if argv is None else argv)
    if not argv or argv[0] in ("-h", "--help", "help"):
        print(usage())
        return 0 if argv else 2
    name, rest = argv[0], argv[1:]
    if name not in COMMANDS:
        near = difflib.get_close_matches(name, list(COMMANDS), n=1, cutoff=0.6)
        hint = "; did you mean `%s`?" % near[0] if near else ""
        print("perseus: no command %r%s (perseus --help lists them)" % (name, hint), file=sys.stderr)
        return 2
    target, prefix, purpose, examples, needs_args = COMMANDS[name]
    fn = _load(target)
    if (needs_args and not rest) or any(a in ("-h", "--help") for a in rest[:1]):
        print("perseus %s: %s\n" % (name, purpose))
        _call(fn, prefix + ["--help"])
        print("\nexamples:\n" + "\n".join("  " + e for e in examples))
        print(EXIT_CODES_TOOL)
        return 0 if rest else 2
    return _call(fn, prefix + rest)


if __name__ == "__main__":
    sys.exit(main())
