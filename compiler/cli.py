"""The ``featuregraph`` command line: a thin shell over the library's API.

Each verb parses its flags, checks that its output can be written, calls the
API (:mod:`featuregraph.compiler.api` and the modules ``import featuregraph``
re-exports), writes the result and says what it found in one line on stderr.
Argument problems the API raises name its parameters; they are reported
under the flags that set them.

Exit codes: 0 done; 2 bad input (one line per problem on stderr: file, field
path, what is wrong; no traceback; no partial output file); 1 internal error;
130 interrupted.  Set ``FEATUREGRAPH_DEBUG=1`` to see the traceback of an
internal error.
"""

from __future__ import annotations

import argparse
import contextlib
import difflib
import json
import math
import os
import re
import sys
import time
import traceback
import warnings
from pathlib import Path

import numpy as np

import featuregraph
from featuregraph.geometry.errors import (FeatureGraphError, FeatureGraphWarning, InputError,
                                          Problem)
from featuregraph.geometry.formats import check_output_path, dumps_document, save_text
from featuregraph.geometry.progress import progress_bar
from featuregraph.projection.engines import PHYSICS
from featuregraph.runtime.calibrated import CALIBRATION_TRIALS

__all__ = ["main", "build_parser", "FLAGS"]

#: A trace CSV smaller than this is checked without a bar: the check takes a
#: fraction of a second, and the bar's rate would be noise.
CHECK_BAR_BYTES = 8 << 20

#: API parameter -> the flag that sets it (others: ``--`` + the name, dashed).
FLAGS = {"actions": "--action", "start_times": "--at", "action": "--action"}


class _Parser(argparse.ArgumentParser):
    """argparse with its errors in the ``featuregraph: WHERE: WHAT`` form, a
    misspelt verb or flag answered with the closest one."""

    def parse_known_args(self, args=None, namespace=None):
        self._argv = list(sys.argv[1:] if args is None else args)
        return super().parse_known_args(args, namespace)

    def error(self, message):  # argparse's own exit code for bad flags is already 2
        sys.stderr.write(f"featuregraph: {self._explained(message)}\n")
        raise SystemExit(2)

    def _explained(self, message):
        verbs = self._verbs()
        choice = re.match(r"argument (\S+): invalid choice: '([^']*)' \(choose from (.*)\)$",
                          message)
        if choice and choice.group(1) in ("VERB", "WHAT"):
            known = [c.strip(" '") for c in choice.group(3).split(",")]
            what = "a verb" if choice.group(1) == "VERB" else f"a kind of {self.prog.split()[-1]}"
            return f"{choice.group(2)}: not {what}{_closest(choice.group(2), known)} " \
                   f"(they are: {', '.join(known)})"
        if message.startswith("unrecognized arguments: "):
            words = message[len("unrecognized arguments: "):].split()
            sub = self._chosen(verbs)
            flags = [o for a in (sub or self)._actions for o in a.option_strings]
            bad = next((w for w in words if w.startswith("-")), words[0])
            name = sub.prog.replace("featuregraph ", "") if sub else "featuregraph"
            return f"{bad}: not a flag of {name}{_closest(bad.split('=')[0], flags)} " \
                   f"(see {sub.prog if sub else 'featuregraph'} --help)"
        need = re.match(r"the following arguments are required: (.*)$", message)
        if need:
            return f"{need.group(1)}: required (see {self.prog} --help)"
        arg = re.match(r"argument ([^:]+): (.*)$", message)
        if arg:
            return f"{arg.group(1).split('/')[-1]}: {arg.group(2)}"
        return f"(arguments): {message}"

    def _verbs(self):
        for a in self._actions:
            if isinstance(a, argparse._SubParsersAction):
                return a.choices
        return {}

    def _chosen(self, verbs):
        """The deepest sub-parser the command line named (``plot graph``)."""
        sub, argv = None, list(getattr(self, "_argv", []))
        while verbs:
            word = next((w for w in argv if w in verbs), None)
            if word is None:
                break
            sub = verbs[word]
            argv = argv[argv.index(word) + 1:]
            verbs = sub._verbs() if isinstance(sub, _Parser) else {}
        return sub


def _closest(word, known):
    close = difflib.get_close_matches(word, list(known), n=1, cutoff=0.6)
    return f": did you mean {close[0]}?" if close else ""


class _Help(argparse.ArgumentDefaultsHelpFormatter):
    """Help that shows every option's default (and none for flags and Nones)."""

    def _get_help_string(self, action):
        text = action.help or ""
        if action.default is None or action.default is False or \
                action.default == argparse.SUPPRESS or action.required or \
                "%(default)" in text or action.option_strings == []:
            return text
        return f"{text} (default: %(default)s)" if text else "(default: %(default)s)"


def _flag_problem(prob: Problem) -> Problem:
    """An API argument problem (``compile_graph(): rollouts: ...``) under its flag."""
    if not prob.file.endswith("()"):
        return prob
    flag = FLAGS.get(prob.path, "--" + prob.path.replace("_", "-"))
    return Problem(flag, "(argument)", prob.message)


def _say(args, text):
    """The one-line summary on stderr (not with --quiet)."""
    if not getattr(args, "quiet", False):
        sys.stderr.write(text + "\n")


def _wrote(started, *paths):
    """The summary's ending: what was written and how long it all took."""
    shown = [str(p) for p in paths if p is not None and str(p) != "-"]
    took = time.perf_counter() - started
    took = f"{took:.1f} s" if took < 120 else f"{took / 60:.1f} min"
    return (f"; wrote {' and '.join(shown)}" if shown else "") + f" in {took}"


def cmd_worlds(args):
    from featuregraph.worlds import describe_bundled, load_world
    rows = describe_bundled()
    width = max(len(r[0]) for r in rows)
    for name, dim, desc in rows:
        print(f"{name:<{width}}  {dim}-D  {desc}")
        print(f"{'':<{width}}       actions: {', '.join(load_world(name).actions)}")
    return 0


def cmd_cspace(args):
    started = time.perf_counter()
    check_output_path(args.output)
    world = featuregraph.load_world(args.world)
    with progress_bar(not args.quiet, "C-space", "step") as progress:
        cs = featuregraph.compute_cspace(world, progress=progress)
    save_text(args.output, dumps_document(cs.to_dict()))
    counts = cs.counts()
    kinds = ", ".join(f"{v} {k}" for k, v in counts.items()
                      if k not in ("manifolds", "adjacency"))
    split = "".join(f"; obstacle {name!r} is not convex: its C-obstacle is {k} convex pieces"
                    for name, k in cs.stats.get("decomposed", {}).items())
    _say(args, f"{world.name}: {counts['manifolds']} manifolds ({kinds}), "
               f"{counts['adjacency']} adjacencies{split}" + _wrote(started, args.output))
    return 0


def cmd_compile(args):
    started = time.perf_counter()
    check_output_path(args.output)
    world = featuregraph.load_world(args.world)
    graph = featuregraph.compile_graph(
        world, seed=args.seed, rollouts=args.rollouts, workers=args.workers,
        scheduler=args.scheduler, actions=args.action, progress=not args.quiet,
        chain=args.chain, backprojection_cells=args.backprojection_cells,
        curved_pieces=args.curved_pieces, loss_impacts=args.loss_impacts, coarse=args.coarse,
        calibration_trials=args.calibration_trials)
    graph.save(args.output)
    doc = graph.document
    _say(args, f"{world.name}: {len(doc['nodes'])} nodes, {len(doc['edges'])} edges, "
               f"{len(doc['models'])} models, {len(doc['ambiguity_groups'])} ambiguity groups"
               + _wrote(started, args.output))
    return 0


def _graph(path):
    return featuregraph.load_graph(path, display_name=path)


def cmd_inspect(args):
    graph = _graph(args.graph)
    if args.action is not None and args.action not in graph.actions:
        raise InputError([Problem(args.graph, "actions", f"no action named {args.action!r} "
                                  f"(the graph has {', '.join(graph.actions)})")])
    st = graph.statistics(args.action)
    if args.json:
        print(json.dumps(st, indent=1))
        return 0
    w = graph.document["world"]["name"]
    print(f"graph of {w}: {st['nodes']} nodes, {st['edges']} edges, {st['models']} models, "
          f"{st['ambiguity_groups']} ambiguity groups")
    for title, key in (("nodes", "nodes_by_kind"), ("edges", "edges_by_kind"),
                       ("models", "models_by_kind")):
        print(f"  {title:<7} " + ", ".join(f"{k} {v}" for k, v in st[key].items()))
    b = st["branching"]
    print(f"  branching  mean {b['mean']:.3f}  max {b['max']}")
    for a, s_ in b["per_action"].items():
        print(f"    {a:<14} mean {s_['mean']:.3f}  max {s_['max']}")
    print(f"  reachable from the start distribution: {st['reachable_from_start']} nodes")
    start = sorted(graph.initial_distribution().items(), key=lambda kv: -kv[1])
    print("  starts in: " + "; ".join(f"{_named(graph, n)}, p {p:.2f}" for n, p in start[:3]))
    if any(t["targets"] for t in st["most_branching"]):
        print("  most branching nodes:")
        for t in st["most_branching"]:
            print(f"    {t['targets']:>3}  {_named(graph, t['node'])}")
    return 0


def _named(graph, node_id) -> str:
    """``label (id)``, or the id alone where the graph has no label for it."""
    label = graph.label(node_id)
    return node_id if label == node_id else f"{label} ({node_id})"


def _simulate_output(args, world):
    """Check ``-o`` for ``--format``; returns the bag options (None for CSV)."""
    if args.format == "csv":
        for flag in ("mount", "bias", "pose_every", "stamp_jitter"):
            if getattr(args, flag) is not None:
                raise InputError([Problem("--" + flag.replace("_", "-"), "(argument)",
                                          "only for --format rosbag1, rosbag2 or mcap")])
        check_output_path(args.output)
        return None
    suffix = {"rosbag1": ".bag", "mcap": ".mcap", "rosbag2": ""}[args.format]
    if not args.output or args.output == "-" or Path(args.output).suffix != suffix or \
            Path(args.output).exists():
        raise InputError([Problem("-o", "(argument)", f"--format {args.format} writes a new "
                                  + (f"{suffix} file" if suffix else "bag folder (no suffix)")
                                  + (f"; {args.output} exists" if args.output and
                                     Path(args.output).exists() else ""))])
    check_output_path(args.output)
    mount = None
    if args.mount is not None:
        vals = _numbers(args.mount, 6, "--mount", "x,y,z in the world's length unit, "
                        "roll,pitch,yaw in radians")
        mount = {"xyz": vals[:3], "rpy": vals[3:]}
    bias = None if args.bias is None else \
        _numbers(args.bias, 6, "--bias", "fx,fy,fz,tx,ty,tz in the sensor frame, N and N m")
    every = 1 if args.pose_every is None else args.pose_every
    jitter = 0.0 if args.stamp_jitter is None else args.stamp_jitter
    if every < 1 or not (jitter >= 0 and math.isfinite(jitter)):
        raise InputError([Problem("--pose-every" if every < 1 else "--stamp-jitter",
                                  "(argument)", "must be positive" if every < 1 else
                                  "must be a finite number >= 0")])
    return {"mount": mount, "bias": bias, "pose_every": every, "stamp_jitter_s": jitter}


def cmd_simulate(args):
    started = time.perf_counter()
    world = featuregraph.load_world(args.world)
    bag = _simulate_output(args, world)
    at = list(args.at or [])
    if len(at) != len(args.action) - 1:
        raise InputError([Problem("--at", "(argument)", f"{len(args.action)} actions need "
                                  f"{len(args.action) - 1} start times (--at), got "
                                  f"{len(at)}")])
    graph = None if args.graph is None else _graph(args.graph)
    explore = None if args.explore is None else (args.explore, args.explore_hz)
    trace = featuregraph.simulate(world, list(zip(args.action, [0.0] + at)), seed=args.seed,
                                  duration=args.duration, graph=graph, explore=explore,
                                  hold=args.hold, progress=not args.quiet,
                                  engine=args.engine)
    if bag is None:
        trace.save(args.output)
    else:
        from featuregraph.runtime.bags import write_bag
        write_bag(trace, args.output, args.format, world=world, seed=args.seed, **bag)
    visited = len(dict.fromkeys(trace.label))
    _say(args, f"{world.name}: {len(trace)} samples, {trace.t[-1] - trace.t[0]:.3f} s, "
               f"{len(args.action)} action{'s' if len(args.action) > 1 else ''}, "
               f"{visited} {'node' if graph is not None else 'contact set'}"
               f"{'s' if visited != 1 else ''} visited ({args.engine} physics)"
               + _wrote(started, args.output if bag is None else
                        f"{args.output} ({args.format})"))
    return 0


def _top_misses(report, k=3) -> str:
    """`` (misses: timing 2.1 %, impact 1.0 %)``: the largest causes of the
    exact-node misses, as fractions of all samples."""
    top = sorted(((v, c) for c, v in report["misses"].items() if v > 0), reverse=True)[:k]
    return " (misses: " + ", ".join(f"{c.replace('_', ' ')} {v:.1%}" for v, c in top) + ")" \
        if top else ""


def cmd_evaluate(args):
    started = time.perf_counter()
    check_output_path(args.output, {".json"}, "report (its picture goes beside it as .png)")
    graph = _graph(args.graph)
    picture = None if not args.output else str(Path(args.output).with_suffix(".png"))
    report = featuregraph.evaluate(graph, args.trials, actions=args.action,
                                   context_free=args.context_free, seed=args.seed,
                                   duration=args.duration, picture=picture,
                                   engine=args.engine,
                                   progress=not args.quiet)
    save_text(args.output, json.dumps(report, indent=1) + "\n")
    cf = report.get("context_free")
    _say(args, f"{report['trials']} trial{'s' if report['trials'] != 1 else ''}, "
               f"{report['samples']} samples: contact state right "
               f"{report['contact_state_accuracy']:.1%}, exact node {report['accuracy']:.1%}"
               + _top_misses(report)
               + (f", context-free {cf['accuracy']:.3f}" if cf else "")
               + f", final node right {report['final_node_correct']:.0%}, sequences right "
                 f"{report['sequences_correct']}/{report['trials']}, "
                 f"{report['unexplained']:.1%} of samples unexplained"
               + _wrote(started, args.output, report.get("picture")))
    return 0


def _numbers(text, width, flag, what):
    """``width`` finite numbers from a comma-separated flag value."""
    try:
        vals = [float(v) for v in text.split(",")]
    except ValueError:
        vals = []
    if len(vals) != width or not all(math.isfinite(v) for v in vals):
        raise InputError([Problem(flag, "(argument)", f"needs {width} finite numbers "
                                  f"({what}), got {text!r}")])
    return vals


def _bias_arg(text, width, what):
    """``--bias``: "auto", "none" or ``width`` numbers."""
    if text in (None, "none", "auto"):
        return text or "none"
    return _numbers(text, width, "--bias", f"or auto, or none: {what}")


def _bag_input(args, graph, warn):
    from featuregraph.runtime.alignment import align_streams
    from featuregraph.runtime.bags import read_bag
    if args.columns:
        raise InputError([Problem("--columns", "(argument)", "maps a CSV file's columns; a "
                                  "bag's values come from its message fields")])
    bias = _bias_arg(args.bias, 6, "fx,fy,fz,tx,ty,tz in the sensor frame, N and N m")
    with progress_bar(not args.quiet, "read bag", "msg") as prog:
        streams = read_bag(args.trace, args.wrench_topic, args.pose_topic, args.action_topic,
                           display_name=args.trace, progress=prog)
    aligned = align_streams(streams, graph.document["world"], bias=bias, action=args.action,
                            file=args.trace, topics=(args.wrench_topic, args.pose_topic))
    if aligned.bias is not None:
        sys.stderr.write(f"featuregraph: {args.trace}: bias removed: {aligned.bias}\n")
    return aligned, f"{len(aligned.segments)} run{'s' if len(aligned.segments) > 1 else ''}"


def _csv_input(args, graph, warn):
    from featuregraph.runtime.alignment import Bias, stationary_bias
    from featuregraph.runtime.columns import parse_columns
    from featuregraph.runtime.tracefile import TraceFile
    for flag in ("wrench_topic", "pose_topic", "action_topic"):
        if getattr(args, flag):
            raise InputError([Problem("--" + flag.replace("_", "-"), "(argument)",
                                      f"{args.trace} is a CSV trace, not a bag (.bag, .mcap, "
                                      ".db3 or a folder with metadata.yaml)")])
    world = graph.document["world"]
    cols = parse_columns(args.columns or "", world)
    trace = TraceFile(args.trace, graph, display_name=args.trace, columns=cols)
    bias = _bias_arg(args.bias, len(trace.frc), ",".join(trace.frc) + " in the world's units")
    big = os.path.getsize(args.trace) >= CHECK_BAR_BYTES
    with progress_bar(not args.quiet and big, "check trace", "B") as check:
        trace.scan(check)
    if bias == "auto":
        first = next(iter(trace.blocks()))
        from featuregraph.geometry.kinds import kind_of
        ntr = kind_of(world).translation_dims
        sigma = float(min(np.atleast_1d(world["sensor"]["position_sigma"])))
        found = stationary_bias(first.t, first.force, first.t, first.position[:, :ntr], sigma,
                                args.trace)
        bias = Bias(found.wrench, found.start_s, found.end_s, found.samples,
                    trace.frc, "the world frame and units")
        sys.stderr.write(f"featuregraph: {args.trace}: bias removed: {bias}\n")
        trace.force_bias = bias.wrench
    elif bias != "none":
        trace.force_bias = np.asarray(bias, float)
    units = "" if cols.scales else " (columns in the world's units)"
    return trace, f"{trace.rows} rows{units}"


def cmd_observe(args):
    from featuregraph.runtime.bags import is_bag
    from featuregraph.runtime.observed import observe_file, unexplained_note
    started = time.perf_counter()
    check_output_path(args.output)
    graph = _graph(args.graph)
    if args.action is not None and args.action not in graph.actions:
        raise InputError([Problem("--action", "(argument)", f"no action named "
                                  f"{args.action!r} (the graph has "
                                  f"{', '.join(graph.actions)})")])

    def warn(note):
        sys.stderr.write(f"featuregraph: warning: {args.trace}: {note}\n")

    source, what = (_bag_input if is_bag(args.trace) else _csv_input)(args, graph, warn)
    with progress_bar(not args.quiet, "observe", "sample") as prog:
        found = observe_file(graph, source, args.output, action=args.action, progress=prog,
                             warn=warn, transition_prior=args.transition_prior)
    best = next(iter(found.last), None)
    _say(args, f"{args.trace}: {what}, {found.samples} conditioned samples, {found.changes} "
               f"changes of the most probable node, last {best} "
               f"({graph.label(best) + ', ' if graph.label(best) != best else ''}"
               f"p = {found.last.get(best, 0.0):.3f}); "
               f"{unexplained_note(found.unexplained, found.samples)}"
               + _wrote(started, args.output))
    return 0


def cmd_export(args):
    from featuregraph.runtime.exports import export_graph
    started = time.perf_counter()
    check_output_path(args.output)
    graph = _graph(args.graph)
    save_text(args.output, export_graph(graph, args.format))
    _say(args, f"{args.graph}: {len(graph.document['nodes'])} nodes as {args.format}"
               + _wrote(started, args.output))
    return 0


def cmd_plot(args):
    from featuregraph.compiler.plots import (picture_suffixes, plot_backprojection,
                                             plot_cspace, plot_graph)
    started = time.perf_counter()
    pages = {".html", ".htm"} if args.what == "graph" else set()
    check_output_path(args.output, picture_suffixes() | pages, "picture")
    if args.what == "cspace":
        plot_cspace(featuregraph.load_world(args.source), args.output, theta=args.theta)
    elif args.what == "graph":
        plot_graph(_graph(args.source), args.output, action=args.action)
    else:
        plot_backprojection(_graph(args.source), args.output, args.action)
    _say(args, f"{args.what} of {args.source}" + _wrote(started, args.output))
    return 0


def _common(parser, output=True, quiet=True, seed=False):
    if output:
        parser.add_argument("-o", "--output", metavar="FILE",
                            help="the output file (default: standard output)")
    if seed:
        parser.add_argument("--seed", type=int, metavar="N", default=0,
                            help="root random seed: the same seed gives byte-identical "
                                 "output")
    if quiet:
        parser.add_argument("--quiet", action="store_true",
                            help="no progress bars or summary line on stderr")


def _verb(sub, name, func, help_text):
    parser = sub.add_parser(name, help=help_text, description=help_text[0].upper() +
                            help_text[1:] + ".", formatter_class=_Help)
    parser.set_defaults(func=func)
    return parser


def build_parser() -> argparse.ArgumentParser:
    """The argument parser (exposed for documentation and tests).

    Examples
    --------
    >>> args = build_parser().parse_args(["compile", "point-hole", "--seed", "3"])
    >>> args.world, args.seed
    ('point-hole', 3)
    """
    p = _Parser(prog="featuregraph", formatter_class=_Help,
                description="Contact feature graphs from world geometry, and the observer "
                            "that consumes them (Eberman 1995). WORLD is a world file or a "
                            "bundled world's name (featuregraph worlds); GRAPH a graph "
                            "file from featuregraph compile.")
    p.add_argument("--version", action="version",
                   version=f"featuregraph {featuregraph.__version__}")
    sub = p.add_subparsers(dest="verb", required=True, parser_class=_Parser, metavar="VERB")
    _verb(sub, "worlds", cmd_worlds, "list the bundled worlds and their actions")
    c = _verb(sub, "cspace", cmd_cspace, "the C-space contact manifolds and their adjacency, "
                                         "as JSON")
    c.add_argument("world", metavar="WORLD", help="a world file or a bundled world's name")
    _common(c)
    co = _verb(sub, "compile", cmd_compile, "the feature graph of a world, as graph JSON")
    co.add_argument("world", metavar="WORLD", help="a world file or a bundled world's name")
    _common(co, quiet=False, seed=True)
    co.add_argument("--rollouts", type=int, metavar="N", default=100,
                    help="cap on Monte-Carlo rollouts per action (0: path edges only); "
                         "batches of 50 stop earlier once no new edge appears")
    co.add_argument("--chain", type=int, metavar="N", default=20,
                    help="rollouts of each action chained from where up to this many "
                         "rollouts of every other action came to rest (0: none)")
    co.add_argument("--backprojection-cells", type=int, metavar="N", default=64,
                    help="grid cells across the box of the back-projection partitions of "
                         "free space (Def. 5.4; planar translating worlds; 0: one free node)")
    co.add_argument("--workers", type=int, metavar="N", default=1,
                    help="worker processes for the rollouts (capped at the cores); the "
                         "graph does not depend on it")
    co.add_argument("--scheduler", metavar="ADDRESS",
                    help="run the rollouts on a Dask distributed cluster (tcp://host:port)")
    co.add_argument("--action", action="append", metavar="NAME",
                    help="only these actions (repeatable; default: all)")
    co.add_argument("--curved-pieces", type=int, default=0, metavar="K",
                    help="also approximate each curved contact by K linear models (§9.2)")
    co.add_argument("--loss-impacts", action="store_true",
                    help="also impact nodes on leaving a constraint (stored elastic energy)")
    co.add_argument("--coarse", action="store_true",
                    help="merge nodes that share all their models (Fig 5.1's coarse graph)")
    co.add_argument("--calibration-trials", type=int, default=None, metavar="N",
                    help="simulated trials per action through the observer, to measure how "
                         "far its answers can be trusted (the graph's calibration; default "
                         f"{CALIBRATION_TRIALS}; 0: none)")
    _common(co, output=False)
    ins = _verb(sub, "inspect", cmd_inspect, "node, edge and model counts and branching "
                                             "factors of a graph")
    ins.add_argument("graph", metavar="GRAPH", help="a graph file")
    ins.add_argument("--action", metavar="NAME",
                     help="branching under this action only (default: every action)")
    ins.add_argument("--json", action="store_true", help="print one JSON object")
    si = _verb(sub, "simulate", cmd_simulate, "a simulated, labelled sensor trace (CSV, or a "
                                               "ROS bag with --format)")
    si.add_argument("world", metavar="WORLD", help="a world file or a bundled world's name")
    si.add_argument("--action", action="append", required=True, metavar="NAME",
                    help="the action (repeat for a sequence; the later ones start --at)")
    si.add_argument("--at", type=float, action="append", metavar="SECONDS",
                    help="start time of the second, third ... action")
    si.add_argument("--duration", type=float, metavar="SECONDS",
                    help="seconds of trace (default: until the body rests 0.3 s after the "
                         "last action began)")
    si.add_argument("--explore", type=float, metavar="LENGTH",
                    help="add a sinusoidal exploratory motion of this amplitude on every "
                         "translational axis (thesis §9.1.1: 0.002; default: none)")
    si.add_argument("--explore-hz", type=float, default=2.0, metavar="HZ",
                    help="its base frequency (the axes run at 1, 1.31, 1.73 times it)")
    si.add_argument("--graph", metavar="GRAPH",
                    help="label samples with this compiled graph's node ids (default: the "
                         "contact sets)")
    si.add_argument("--engine", choices=list(PHYSICS), default="native",
                    help="the physics of the trace: " + "; ".join(
                        f"{name} ({what})" for name, (_, what) in PHYSICS.items()))
    si.add_argument("--hold", type=float, default=0.0, metavar="SECONDS",
                    help="the body held at rest at its start before the first action (a "
                         "recording's stationary lead-in: what observe --bias auto measures)")
    si.add_argument("--format", choices=["csv", "rosbag1", "rosbag2", "mcap"], default="csv",
                    help="csv (the trace file), or a bag as a robot records it: /wrench "
                         "(WrenchStamped, the sensor's frame), /pose (PoseStamped), /action "
                         "(String); rosbag1 writes FILE.bag, rosbag2 a folder (sqlite3), "
                         "mcap FILE.mcap")
    si.add_argument("--mount", metavar="X,Y,Z,ROLL,PITCH,YAW",
                    help="a bag's sensor frame in the body's frame (default: the world's "
                         "sensor.mount, else the body frame)")
    si.add_argument("--bias", metavar="FX,FY,FZ,TX,TY,TZ",
                    help="a bag's sensor offset, added to every wrench (N, N m)")
    si.add_argument("--pose-every", type=int, metavar="K",
                    help="a bag's pose at 1/K of the wrench's rate (default: 1)")
    si.add_argument("--stamp-jitter", type=float, metavar="SECONDS",
                    help="a bag's header stamps jittered with this standard deviation "
                         "(default: 0)")
    _common(si, seed=True)
    ev = _verb(sub, "evaluate", cmd_evaluate, "simulated trials through the observer: a JSON "
                                              "report (accuracy, confusion, delays) and a "
                                              "picture of one trial")
    ev.add_argument("graph", metavar="GRAPH", help="a graph file")
    ev.add_argument("--trials", type=int, required=True, metavar="N",
                    help="trials per action")
    ev.add_argument("--action", action="append", metavar="NAME",
                    help="only these actions (repeatable; default: all)")
    ev.add_argument("--context-free", action="store_true",
                    help="also score the context-free baseline (every node may follow "
                         "every node, uniform start)")
    ev.add_argument("--duration", type=float, metavar="SECONDS",
                    help="seconds per trial (default: until the body rests)")
    ev.add_argument("--engine", choices=list(PHYSICS), default="native",
                    help="the physics engine of the trials: " + "; ".join(
                        f"{name} ({what})" for name, (_, what) in PHYSICS.items()))
    ev.add_argument("-o", "--output", metavar="REPORT.json",
                    help="the report, and the picture beside it as REPORT.png (default: "
                         "the report on standard output, no picture)")
    _common(ev, output=False, seed=True)
    ob = _verb(sub, "observe", cmd_observe, "run the observer over a sensor trace: "
                                            "per-sample node probabilities (CSV)")
    ob.add_argument("graph", metavar="GRAPH", help="a graph file")
    ob.add_argument("trace", metavar="INPUT", help="a trace CSV (t, positions, forces, "
                                                   "optional action and label), or a ROS bag: "
                                                   "a .bag, .mcap or .db3 file or a ROS 2 bag "
                                                   "folder")
    ob.add_argument("--wrench-topic", metavar="TOPIC",
                    help="a bag's geometry_msgs/WrenchStamped (or Wrench) topic")
    ob.add_argument("--pose-topic", metavar="TOPIC",
                    help="a bag's PoseStamped or TransformStamped topic, or /tf:CHILD_FRAME")
    ob.add_argument("--action-topic", metavar="TOPIC",
                    help="a bag's std_msgs/String topic naming the action in force")
    ob.add_argument("--columns", metavar="NAME=COLUMN[UNIT],...",
                    help="a CSV's own column names (and units: t=time[ms],x=X[mm],fx=Fx[N]); "
                         "unmapped columns keep the contract's names, and a column without "
                         "a unit is in the world's units")
    ob.add_argument("--bias", metavar="auto|none|V1,...",
                    help="the force sensor's offset to remove: auto (the mean over the "
                         "initial stationary segment, at least 0.1 s), none, or numbers (a "
                         "bag: fx,fy,fz,tx,ty,tz in the sensor frame; a CSV: its force "
                         "columns) (default: none)")
    ob.add_argument("--action", metavar="NAME",
                    help="the action in force where the trace has no action column "
                         "(default: the graph's first)")
    ob.add_argument("--transition-prior", action="store_true",
                    help="add the compiled transition probabilities as a log prior on "
                         "branching (not in the thesis)")
    _common(ob)
    ex = _verb(sub, "export", cmd_export, "the graph in other tools' formats")
    ex.add_argument("graph", metavar="GRAPH", help="a graph file")
    ex.add_argument("--format", required=True, choices=["graphml", "dot", "node-link"],
                    help="graphml (yEd, Gephi, networkx), dot (Graphviz) or node-link "
                         "(networkx JSON)")
    _common(ex, quiet=False)
    pl = _verb(sub, "plot", cmd_plot, "pictures (PNG, SVG or PDF by the file's extension)")
    kinds = pl.add_subparsers(dest="what", required=True, parser_class=_Parser,
                              metavar="WHAT")
    pc = _verb(kinds, "cspace", cmd_plot, "the C-space of a world: a planar world's slice, a "
                                          "3-D world's manifolds in perspective")
    pc.add_argument("source", metavar="WORLD", help="a world file or a bundled world's name")
    pc.add_argument("--theta", type=float, metavar="RADIANS",
                    help="orientation of the slice for a rotating polygon (default: the "
                         "start orientation)")
    pg = _verb(kinds, "graph", cmd_plot, "the feature graph, folded into groups, in layers "
                                         "from the start (FILE.html: an interactive page)")
    pg.add_argument("source", metavar="GRAPH", help="a graph file")
    pg.add_argument("--action", metavar="NAME",
                    help="draw only this action's edges (default: every action's)")
    pb = _verb(kinds, "backprojection", cmd_plot, "the back-projection partitions of free "
                                                  "space under an action (Fig 5.4)")
    pb.add_argument("source", metavar="GRAPH", help="a graph file")
    pb.add_argument("--action", metavar="NAME", required=True, help="the action")
    for parser, page in ((pc, ""), (pg, "; .html: an interactive page"), (pb, "")):
        parser.add_argument("-o", "--output", metavar="FILE", required=True,
                            help=f"the picture file (.png, .svg, .pdf, ...{page})")
        _common(parser, output=False)
    return p


def _show_warning(message, category, filename, lineno, file=None, line=None):
    """Warnings as one ``featuregraph: warning:`` line each on stderr."""
    sys.stderr.write(f"featuregraph: warning: {message}\n")


def main(argv=None) -> int:
    """Entry point of the ``featuregraph`` console script.

    Examples
    --------
    >>> main(["--version"])  # doctest: +ELLIPSIS
    featuregraph ...
    0
    >>> main(["inspect", "no-such.graph.json"])
    2
    """
    parser = build_parser()
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("always", FeatureGraphWarning)
            warnings.showwarning = _show_warning
            try:
                args = parser.parse_args(argv)
            except SystemExit as exc:       # --help, --version, a bad flag (2)
                return int(exc.code or 0)
            return int(args.func(args) or 0)
    except KeyboardInterrupt:
        sys.stderr.write("featuregraph: interrupted\n")
        return 130
    except InputError as exc:
        for prob in exc.problems:
            sys.stderr.write(f"featuregraph: {_flag_problem(prob)}\n")
        return 2
    except BrokenPipeError:
        return 0
    except FeatureGraphError as exc:
        sys.stderr.write(f"featuregraph: error: {exc}\n")
        return 1
    except Exception as exc:  # an internal error: say so in one line
        if os.environ.get("FEATUREGRAPH_DEBUG"):
            traceback.print_exc()
        sys.stderr.write(f"featuregraph: internal error: {type(exc).__name__}: {exc} "
                         "(set FEATUREGRAPH_DEBUG=1 for the traceback)\n")
        return 1


def run() -> None:
    """The ``featuregraph`` command: :func:`main`, then exit with its code.  After
    an interrupt it exits at once (130) without the interpreter's exit handlers:
    a process pool's management thread can wait there forever on workers that
    were already terminated (the output files and workers are cleaned up before
    :func:`main` returns)."""
    code = main()
    if code == 130:
        for stream in (sys.stdout, sys.stderr):
            with contextlib.suppress(Exception):
                stream.flush()
        os._exit(130)
    raise SystemExit(code)


if __name__ == "__main__":  # pragma: no cover
    run()
