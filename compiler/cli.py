"""The ``featuregraph`` command line (verbs and exit codes fixed in CONTRACT.md).

Exit codes: 0 done; 2 bad input (one line per problem on stderr: file, field
path, what is wrong; no traceback; no partial output file); 1 internal error.
Set ``FEATUREGRAPH_DEBUG=1`` to see the traceback of an internal error.
"""

from __future__ import annotations

import argparse
import math
import os
import re
import sys
import traceback
from pathlib import Path

from featuregraph.geometry.errors import FeatureGraphError, InputError, Problem

__all__ = ["main", "build_parser", "resolve_world", "MAX_ROLLOUTS", "MAX_CURVED_PIECES",
           "MAX_BACKPROJECTION_CELLS", "MAX_TRIALS"]

#: Largest ``--rollouts`` / ``--chain`` accepted (a million rollouts take days).
MAX_ROLLOUTS = 1_000_000
#: Largest ``--curved-pieces``.
MAX_CURVED_PIECES = 64
#: Largest ``--backprojection-cells``, and the memory one grid cell costs.
MAX_BACKPROJECTION_CELLS = 1024
BACKPROJECTION_BYTES_PER_CELL = 48
#: Largest ``--trials`` per action.
MAX_TRIALS = 10_000
_SCHEDULER = re.compile(r"^(tcp|tls|inproc|ucx)://[^\s/:]+(:[0-9]{1,5})?/?$")


class _Parser(argparse.ArgumentParser):
    def error(self, message):  # argparse's own exit code for bad flags is already 2
        self.print_usage(sys.stderr)
        sys.stderr.write(f"featuregraph: {message}\n")
        raise SystemExit(2)


def resolve_world(arg: str):
    """Load a world given a path or the name of a bundled world.

    Raises
    ------
    InputError
        If ``arg`` is neither a readable file nor a bundled world's name, or
        the world is invalid.
    """
    from featuregraph.geometry.world import load_world
    from featuregraph.worlds import bundled_world_path, bundled_world_paths
    path = Path(arg)
    if path.is_file():
        return load_world(path, display_name=arg)
    if path.is_dir():
        raise InputError([Problem(arg, "(file)", "is a folder, not a world file")])
    bundled = bundled_world_path(arg)
    if bundled is not None:
        return load_world(bundled, display_name=arg)
    names = ", ".join(bundled_world_paths())
    raise InputError([Problem(arg, "(file)", f"no such file, and no bundled world of that "
                                             f"name (bundled: {names})")])


def _emit(text: str, out: str | None):
    from featuregraph.geometry.formats import write_text_atomic
    if out is None or out == "-":
        sys.stdout.write(text)
    else:
        write_text_atomic(out, text)


def _check_output(out: str | None, suffixes=None, what="output"):
    """Refuse an output path that cannot be written, before any work is done.

    Parameters
    ----------
    out : str or None
        The ``-o`` argument (``None`` or ``-``: standard output).
    suffixes : collection of str, optional
        The file endings this output may have (lower case, with the dot).
    """
    if out is None or out == "-":
        return
    if out == "":
        raise InputError([Problem("-o", "(argument)", "empty file name")])
    path = Path(out)
    if path.is_dir():
        raise InputError([Problem(out, "(file)", "is a folder: give the output a file name "
                                                 "inside it")])
    parent = path.resolve().parent
    if not parent.is_dir():
        raise InputError([Problem(out, "(file)", "the output folder does not exist")])
    if suffixes is not None and path.suffix.lower() not in suffixes:
        raise InputError([Problem(out, "(file)", f"the {what} must end in "
                                  f"{' or '.join(sorted(suffixes))} (got "
                                  f"{path.suffix or 'no extension'!r})")])
    import tempfile
    try:
        fd, probe = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=str(parent))
    except OSError as exc:
        raise InputError([Problem(out, "(file)", f"cannot write in {str(parent)!r}: "
                                  f"{exc.strerror or exc}")]) from None
    os.close(fd)
    os.unlink(probe)


def _picture_suffixes():
    """File endings matplotlib can write (png, svg, pdf, ...)."""
    from matplotlib.figure import Figure
    return {"." + k for k in Figure().canvas.get_supported_filetypes()}


def _finite(flag, value, problems):
    """Append a problem unless ``value`` (a flag's number) is positive and finite."""
    if value is None:
        return
    if not (math.isfinite(value) and value > 0):
        problems.append(Problem(flag, "(argument)", f"must be a positive finite number, "
                                f"got {value!r}"))


def _workers(requested):
    """Cap ``--workers`` at the cores, saying so on stderr."""
    from featuregraph.projection.pool import worker_count
    got = worker_count(requested)
    if got < requested:
        sys.stderr.write(f"featuregraph: --workers {requested}: this machine has {got} "
                         f"core{'s' if got > 1 else ''}; using {got}\n")
    return got


class _progress_bar:
    """Context manager giving a ``progress(done, total)`` callback drawing a tqdm
    bar on stderr (``None`` when quiet)."""

    def __init__(self, quiet, desc):
        self.quiet, self.desc, self.bar = quiet, desc, None

    def __enter__(self):
        if self.quiet:
            return None

        def progress(done, total, **postfix):
            if self.bar is None:
                from tqdm import tqdm
                self.bar = tqdm(total=total, desc=self.desc, file=sys.stderr, leave=False)
            if postfix:
                self.bar.set_postfix(postfix, refresh=False)
            self.bar.update(done - self.bar.n)
        return progress

    def __exit__(self, *exc):
        if self.bar is not None:
            self.bar.close()
        return False


def cmd_worlds(args):
    from featuregraph.worlds import describe_bundled
    rows = describe_bundled()
    width = max(len(r[0]) for r in rows)
    for name, dim, desc in rows:
        print(f"{name:<{width}}  {dim}-D  {desc}")
    return 0


def cmd_cspace(args):
    from featuregraph.geometry.cspace import compute_cspace
    from featuregraph.geometry.formats import dumps_document
    _check_output(args.output)
    world = resolve_world(args.world)
    with _progress_bar(args.quiet, "C-space") as progress:
        cs = compute_cspace(world, progress=progress)
    _emit(dumps_document(cs.to_json()), args.output)
    if not args.quiet:
        counts = cs.counts()
        sys.stderr.write(f"{world.name}: {counts['manifolds']} manifolds "
                         f"({', '.join(f'{v} {k}' for k, v in counts.items() if k not in ('manifolds', 'adjacency'))}), "
                         f"{counts['adjacency']} adjacencies, {cs.stats['seconds']:.2f} s\n")
    return 0


def cmd_compile(args):
    from featuregraph.compiler.graph import build_graph_document
    from featuregraph.geometry.cspace import compute_cspace
    from featuregraph.geometry.formats import dumps_document, validate_document
    _check_output(args.output)
    world = resolve_world(args.world)
    problems = []
    for name in args.action or []:
        if name not in world.actions:
            problems.append(Problem(args.world, "actions", f"no action named {name!r} (the "
                                    f"world has {', '.join(world.actions)})"))
    for flag, value, most in (("--rollouts", args.rollouts, MAX_ROLLOUTS),
                              ("--seed", args.seed, 2 ** 63 - 1),
                              ("--workers", args.workers, None),
                              ("--curved-pieces", args.curved_pieces, MAX_CURVED_PIECES),
                              ("--chain", args.chain, MAX_ROLLOUTS),
                              ("--backprojection-cells", args.backprojection_cells,
                               MAX_BACKPROJECTION_CELLS)):
        if value is not None and value < (1 if flag == "--workers" else 0):
            problems.append(Problem(flag, "(argument)", f"must be "
                                    f"{'positive' if flag == '--workers' else 'non-negative'}, "
                                    f"got {value}"))
        elif most is not None and value > most:
            extra = ""
            if flag == "--backprojection-cells":
                extra = (f": a grid of up to {value ** 2:.3g} cells would need about "
                         f"{value ** 2 * BACKPROJECTION_BYTES_PER_CELL / 2 ** 30:.3g} GiB")
            problems.append(Problem(flag, "(argument)", f"{value} is more than the {most} "
                                    f"this accepts{extra}"))
    if args.scheduler is not None and not _SCHEDULER.match(args.scheduler):
        problems.append(Problem("--scheduler", "(argument)", f"{args.scheduler!r} is not a "
                                "scheduler address (tcp://HOST:PORT)"))
    if problems:
        raise InputError(problems)
    args.workers = _workers(args.workers)
    with _progress_bar(args.quiet, "C-space") as progress:
        cs = compute_cspace(world, progress=progress)
    executor, client, workers = None, None, args.workers
    if args.scheduler and args.rollouts > 0:
        try:
            from distributed import Client
        except ImportError:
            raise InputError([Problem("--scheduler", "(argument)", "needs the 'distributed' "
                                      "package: pip install 'featuregraph[dask]'")]) from None
        try:
            client = Client(args.scheduler, timeout="10s")
        except (OSError, TimeoutError, ValueError, TypeError) as exc:
            raise InputError([Problem("--scheduler", "(argument)",
                                      f"cannot reach {args.scheduler}: {exc}")]) from None
        executor = client.get_executor()
        workers = max(1, sum(client.nthreads().values()))

    import contextlib

    @contextlib.contextmanager
    def progress_factory(label):
        with _progress_bar(args.quiet, label) as prog:
            yield None if prog is None else \
                (lambda d, n, e, w: prog(d, n, edges=e, widest=f"{w:.3f}"))

    projection = None
    if args.rollouts > 0:
        from featuregraph.projection.forward import ForwardProjection
        projection = ForwardProjection(world, cs, seed=args.seed, rollouts=args.rollouts,
                                       chain=args.chain, workers=workers, executor=executor,
                                       progress_factory=progress_factory,
                                       actions=args.action,
                                       backprojection_cells=args.backprojection_cells)
    try:
        doc = build_graph_document(world, cs, seed=args.seed, rollouts=args.rollouts,
                                   actions=args.action, curved_pieces=args.curved_pieces,
                                   loss_impacts=args.loss_impacts, coarse=args.coarse,
                                   projection=projection)
    finally:
        if client is not None:
            client.close()
    validate_document(doc, "graph", "(graph output)")
    _emit(dumps_document(doc), args.output)
    if not args.quiet:
        sys.stderr.write(f"{world.name}: {len(doc['nodes'])} nodes, {len(doc['edges'])} edges, "
                         f"{len(doc['models'])} models, {len(doc['ambiguity_groups'])} "
                         f"ambiguity groups\n")
    return 0


def _load_graph_arg(path):
    from featuregraph.runtime.graphio import load_graph
    if Path(path).is_dir():
        raise InputError([Problem(path, "(file)", "is a folder, not a graph file")])
    if not Path(path).is_file():
        raise InputError([Problem(path, "(file)", "no such file")])
    return load_graph(path, display_name=path)


def cmd_inspect(args):
    import json
    from featuregraph.runtime.graphio import graph_statistics
    graph = _load_graph_arg(args.graph)
    if args.action is not None and args.action not in graph.actions:
        raise InputError([Problem(args.graph, "actions", f"no action named {args.action!r} "
                                  f"(the graph has {', '.join(graph.actions)})")])
    st = graph_statistics(graph, args.action)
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
    if any(t["targets"] for t in st["most_branching"]):
        print("  most branching nodes:")
        for t in st["most_branching"]:
            print(f"    {t['targets']:>3}  {t['node']}")
    return 0


def cmd_simulate(args):
    import csv
    import io
    from featuregraph.geometry.cspace import compute_cspace
    from featuregraph.geometry.world import trace_columns
    from featuregraph.projection.sensing import simulate_trace
    _check_output(args.output)
    world = resolve_world(args.world)
    problems = []
    names = args.action
    for name in names:
        if name not in world.actions:
            problems.append(Problem(args.world, "actions", f"no action named {name!r} (the "
                                    f"world has {', '.join(world.actions)})"))
    at = list(args.at or [])
    if any(not math.isfinite(a) for a in at):
        problems.append(Problem("--at", "(argument)", f"start times must be finite, got "
                                f"{', '.join(map(repr, at))}"))
        at = []
        names = names[:1]
    if len(at) != len(names) - 1:
        problems.append(Problem("--at", "(argument)", f"{len(names)} actions need "
                                f"{len(names) - 1} start times (--at), got {len(at)}"))
    elif any(b <= a for a, b in zip([0.0] + at, at)):
        problems.append(Problem("--at", "(argument)", "start times must be positive and "
                                "increasing"))
    _finite("--duration", args.duration, problems)
    if args.seed < 0:
        problems.append(Problem("--seed", "(argument)", "must be non-negative"))
    explore = None
    if args.explore is not None:
        if not (args.explore > 0 and math.isfinite(args.explore)):
            problems.append(Problem("--explore", "(argument)", "must be a positive length"))
        if not (args.explore_hz > 0 and math.isfinite(args.explore_hz)):
            problems.append(Problem("--explore-hz", "(argument)", "must be positive"))
        explore = (args.explore, args.explore_hz)
    graph_doc = None
    if args.graph is not None:
        graph = _load_graph_arg(args.graph)
        if graph.document["world"] != world.document:
            problems.append(Problem(args.graph, "world", "the graph was compiled from "
                                    "another world (its world block differs)"))
        graph_doc = graph.document
    if problems:
        raise InputError(problems)
    with _progress_bar(args.quiet, "C-space") as progress:
        cs = compute_cspace(world, progress=progress)
    tr = simulate_trace(world, cs, list(zip(names, [0.0] + at)), seed=args.seed,
                        duration=args.duration, graph_doc=graph_doc, explore=explore)
    pos, frc = trace_columns(world.document)
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(["t", *pos, *frc, "action", "label"])
    for i in range(len(tr["t"])):
        w.writerow([repr(float(tr["t"][i])), *(repr(float(v)) for v in tr["position"][i]),
                    *(repr(float(v)) for v in tr["force"][i]), tr["action"][i],
                    tr["label"][i]])
    _emit(buf.getvalue(), args.output)
    return 0


def _graph_world(graph, graph_path):
    """The world a graph was compiled from (mesh paths resolved next to the bundled
    world of the same name and document, else next to the graph file)."""
    from featuregraph.geometry.world import load_world, world_from_dict
    from featuregraph.worlds import bundled_world_paths
    doc = graph.document["world"]
    bundled = bundled_world_paths().get(doc.get("name"))
    if bundled is not None:
        w = load_world(bundled)
        if w.document == doc:
            return w
    folder = Path(graph_path).resolve().parent
    try:
        return world_from_dict(doc, file=graph_path, folder=folder)
    except InputError as exc:
        raise InputError([Problem(p.file, f"world.{p.path}", p.message +
                                  (f" (mesh paths of a graph's world are looked up next to "
                                   f"the graph file, in {str(folder)!r})"
                                   if ".mesh" in p.path else ""))
                          for p in exc.problems]) from None


def cmd_evaluate(args):
    import json
    from featuregraph.compiler.evaluate import evaluate_graph, plot_trial
    from featuregraph.geometry.cspace import compute_cspace
    _check_output(args.output, {".json"}, "report (its picture goes beside it as .png)")
    graph = _load_graph_arg(args.graph)
    problems = []
    if args.trials < 1:
        problems.append(Problem("--trials", "(argument)", "must be positive"))
    elif args.trials > MAX_TRIALS:
        problems.append(Problem("--trials", "(argument)", f"{args.trials} is more than the "
                                f"{MAX_TRIALS} trials per action this accepts"))
    if args.seed < 0:
        problems.append(Problem("--seed", "(argument)", "must be non-negative"))
    for name in args.action or []:
        if name not in graph.actions:
            problems.append(Problem(args.graph, "actions", f"no action named {name!r} (the "
                                    f"graph has {', '.join(graph.actions)})"))
    _finite("--duration", args.duration, problems)
    if problems:
        raise InputError(problems)
    world = _graph_world(graph, args.graph)
    with _progress_bar(args.quiet, "C-space") as progress:
        cs = compute_cspace(world, progress=progress)
    with _progress_bar(args.quiet, "trials") as prog:
        report, typical = evaluate_graph(graph, world, cs, args.trials, seed=args.seed,
                                         actions=args.action, context_free=args.context_free,
                                         duration=args.duration, progress=prog)
    from featuregraph.geometry.formats import validate_document
    if args.output:
        picture = str(Path(args.output).with_suffix(".png"))
        plot_trial(typical, picture)
        report["picture"] = picture
    validate_document(report, "evaluation", args.output or "(stdout)")
    _emit(json.dumps(report, indent=1) + "\n", args.output)
    return 0


def cmd_observe(args):
    from featuregraph.runtime.traces import format_output, observe_trace, read_trace
    _check_output(args.output)
    graph = _load_graph_arg(args.graph)
    if args.action is not None and args.action not in graph.actions:
        raise InputError([Problem("--action", "(argument)", f"no action named "
                                  f"{args.action!r} (the graph has "
                                  f"{', '.join(graph.actions)})")])
    if Path(args.trace).is_dir():
        raise InputError([Problem(args.trace, "(file)", "is a folder, not a trace file")])
    if not Path(args.trace).is_file():
        raise InputError([Problem(args.trace, "(file)", "no such file")])
    trace = read_trace(args.trace, graph.document["world"], graph.actions,
                       display_name=args.trace)
    for note in trace.notes:
        sys.stderr.write(f"featuregraph: warning: {args.trace}: {note}\n")
    with _progress_bar(args.quiet, "observe") as prog:
        cb = None if prog is None else (lambda d, n: prog(d, n))
        results = observe_trace(graph, trace, action=args.action, progress=cb,
                                transition_prior=args.transition_prior)
    _emit(format_output(results), args.output)
    return 0


def cmd_export(args):
    from featuregraph.runtime.exports import export_graph
    _check_output(args.output)
    graph = _load_graph_arg(args.graph)
    _emit(export_graph(graph, args.format), args.output)
    return 0


def cmd_plot(args):
    from featuregraph.compiler.plots import plot_backprojection, plot_cspace, plot_graph
    _check_output(args.output, _picture_suffixes(), "picture")
    if args.theta is not None and not math.isfinite(args.theta):
        raise InputError([Problem("--theta", "(argument)", f"must be a finite angle in "
                                  f"radians, got {args.theta!r}")])
    if args.what != "cspace" and args.theta is not None:
        raise InputError([Problem("--theta", "(argument)", "only 'plot cspace' of a rotating "
                                  "polygon world takes --theta")])
    if args.what == "cspace":
        world = resolve_world(args.source)
        if args.theta is not None and not world.rotating:
            raise InputError([Problem("--theta", "(argument)", f"{args.source} is not a "
                                      "rotating polygon world: its C-space has no theta "
                                      "to slice at")])
        plot_cspace(world, args.output, theta=args.theta)
        return 0
    graph = _load_graph_arg(args.source)
    if args.action is not None and args.action not in graph.actions:
        raise InputError([Problem(args.source, "actions", f"no action named "
                                  f"{args.action!r}")])
    if args.what == "graph":
        plot_graph(graph, args.output, action=args.action)
        return 0
    if args.action is None:
        raise InputError([Problem("--action", "(argument)", "plot backprojection needs "
                                  "--action NAME")])
    if not any(n.get("action") == args.action for n in graph.document["nodes"]):
        raise InputError([Problem(args.source, "nodes", f"the graph has no back-projection "
                                  f"partitions for action {args.action!r} (compiled with "
                                  "--backprojection-cells 0, or not a planar translating "
                                  "world)")])
    plot_backprojection(graph, args.output, args.action)
    return 0


def build_parser() -> argparse.ArgumentParser:
    """The argument parser (exposed for documentation and tests)."""
    p = _Parser(prog="featuregraph",
                description="Contact feature graphs from world geometry (Eberman 1995).")
    sub = p.add_subparsers(dest="verb", required=True, parser_class=_Parser)
    w = sub.add_parser("worlds", help="list the bundled worlds")
    w.set_defaults(func=cmd_worlds)
    c = sub.add_parser("cspace", help="C-space contact manifolds and their adjacency, as JSON")
    c.add_argument("world", metavar="WORLD", help="world file or bundled world name")
    c.add_argument("-o", "--output", metavar="FILE")
    c.add_argument("--quiet", action="store_true", help="no progress or summary on stderr")
    c.set_defaults(func=cmd_cspace)
    co = sub.add_parser("compile", help="the feature graph of a world, as graph JSON")
    co.add_argument("world", metavar="WORLD")
    co.add_argument("-o", "--output", metavar="FILE")
    co.add_argument("--rollouts", type=int, default=100,
                    help="cap on Monte-Carlo rollouts per action (0: path edges only); "
                         "batches of 50 stop earlier once no new edge appears")
    co.add_argument("--backprojection-cells", type=int, default=64,
                    help="grid cells across the box of the back-projection partitions of "
                         "free space (Def. 5.4; planar translating worlds; 0: one free node)")
    co.add_argument("--chain", type=int, default=20,
                    help="rollouts of each action chained from where up to this many "
                         "rollouts of every other action came to rest (0: none)")
    co.add_argument("--seed", type=int, default=0)
    co.add_argument("--workers", type=int, default=1)
    co.add_argument("--scheduler", metavar="ADDRESS", default=None,
                    help="run the rollouts on a Dask distributed cluster (tcp://host:port)")
    co.add_argument("--action", action="append", metavar="NAME",
                    help="only these actions (repeatable; default all)")
    co.add_argument("--curved-pieces", type=int, default=0, metavar="K",
                    help="also approximate each curved contact by K linear models (§9.2)")
    co.add_argument("--loss-impacts", action="store_true",
                    help="also impact nodes on leaving a constraint (stored elastic energy)")
    co.add_argument("--coarse", action="store_true",
                    help="merge nodes that share all their models (Fig 5.1's coarse graph)")
    co.add_argument("--quiet", action="store_true")
    co.set_defaults(func=cmd_compile)
    ins = sub.add_parser("inspect", help="node, edge and model counts, branching factors")
    ins.add_argument("graph", metavar="GRAPH")
    ins.add_argument("--action", metavar="NAME")
    ins.add_argument("--json", action="store_true", help="print one JSON object")
    ins.set_defaults(func=cmd_inspect)
    si = sub.add_parser("simulate", help="a simulated, labelled sensor trace (CSV)")
    si.add_argument("world", metavar="WORLD")
    si.add_argument("--action", action="append", required=True, metavar="NAME",
                    help="the action (repeat for a sequence; the later ones start --at)")
    si.add_argument("--at", type=float, action="append", metavar="SECONDS",
                    help="start time of the second, third ... action")
    si.add_argument("--seed", type=int, default=0)
    si.add_argument("--duration", type=float, default=None, metavar="SECONDS",
                    help="default: until the body rests 0.3 s after the last action began")
    si.add_argument("--explore", type=float, default=None, metavar="LENGTH",
                    help="add a sinusoidal exploratory motion of this amplitude on every "
                         "translational axis (thesis §9.1.1: 0.002)")
    si.add_argument("--explore-hz", type=float, default=2.0, metavar="HZ",
                    help="its base frequency (the axes run at 1, 1.31, 1.73 times it)")
    si.add_argument("--graph", metavar="GRAPH",
                    help="label samples with this compiled graph's node ids")
    si.add_argument("-o", "--output", metavar="FILE")
    si.add_argument("--quiet", action="store_true")
    si.set_defaults(func=cmd_simulate)
    ev = sub.add_parser("evaluate", help="simulated trials through the observer: a JSON "
                                          "report (accuracy, confusion, delays) and a "
                                          "picture of one trial")
    ev.add_argument("graph", metavar="GRAPH")
    ev.add_argument("--trials", type=int, required=True, metavar="N",
                    help="trials per action")
    ev.add_argument("--action", action="append", metavar="NAME",
                    help="only these actions (default all)")
    ev.add_argument("--context-free", action="store_true",
                    help="also score the context-free baseline (every node may follow "
                         "every node, uniform start)")
    ev.add_argument("--seed", type=int, default=0)
    ev.add_argument("--duration", type=float, default=None, metavar="SECONDS",
                    help="seconds per trial (default: until the body rests)")
    ev.add_argument("-o", "--output", metavar="REPORT.json",
                    help="the report; the picture goes beside it as REPORT.png")
    ev.add_argument("--quiet", action="store_true")
    ev.set_defaults(func=cmd_evaluate)
    ob = sub.add_parser("observe", help="run the observer over a sensor trace: per-sample "
                                         "node probabilities (CSV)")
    ob.add_argument("graph", metavar="GRAPH")
    ob.add_argument("trace", metavar="TRACE")
    ob.add_argument("--action", metavar="NAME",
                    help="the action in force where the trace has no action column "
                         "(default: the graph's first)")
    ob.add_argument("--transition-prior", action="store_true",
                    help="add the compiled transition probabilities as a log prior on "
                         "branching (not in the thesis)")
    ob.add_argument("-o", "--output", metavar="FILE")
    ob.add_argument("--quiet", action="store_true")
    ob.set_defaults(func=cmd_observe)
    ex = sub.add_parser("export", help="the graph in other tools' formats")
    ex.add_argument("graph", metavar="GRAPH")
    ex.add_argument("--format", required=True, choices=["graphml", "dot", "node-link"])
    ex.add_argument("-o", "--output", metavar="FILE")
    ex.set_defaults(func=cmd_export)
    pl = sub.add_parser("plot", help="pictures (PNG/SVG/PDF by the file's extension)")
    pl.add_argument("what", choices=["cspace", "graph", "backprojection"],
                    help="cspace WORLD: the C-space (slice) of a world; graph GRAPH: the "
                         "feature graph in layers from the start; backprojection GRAPH "
                         "--action NAME: the partitions of free space (Fig 5.4)")
    pl.add_argument("source", metavar="WORLD|GRAPH")
    pl.add_argument("--action", metavar="NAME",
                    help="graph: draw this action's edges; backprojection: its partitions")
    pl.add_argument("-o", "--output", metavar="FILE", required=True)
    pl.add_argument("--theta", type=float, default=None,
                    help="orientation of the slice for a rotating polygon (radians)")
    pl.set_defaults(func=cmd_plot)
    return p


def main(argv=None) -> int:
    """Entry point of the ``featuregraph`` console script."""
    parser = build_parser()
    try:
        args = parser.parse_args(argv)
        return int(args.func(args) or 0)
    except KeyboardInterrupt:
        sys.stderr.write("featuregraph: interrupted\n")
        return 130
    except InputError as exc:
        for prob in exc.problems:
            sys.stderr.write(f"featuregraph: {prob}\n")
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


if __name__ == "__main__":  # pragma: no cover
    raise SystemExit(main())
