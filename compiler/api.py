"""The library's top-level functions: check the arguments, then run the pipeline.

``import featuregraph as fg`` re-exports :func:`compile_graph`,
:func:`simulate` and :func:`evaluate` from here (with :func:`load_world`,
:func:`load_graph`, :func:`read_trace` and :class:`Observer` from the modules
that own them).  Every argument problem is an :class:`InputError` whose
problems name the function and the parameter (``compile_graph(): rollouts:
...``), every one at once; the command line reports them under its flags.
"""

from __future__ import annotations

import contextlib
import math
import os
import re
import warnings
from pathlib import Path

from featuregraph.geometry.cspace import CSpace, compute_cspace
from featuregraph.geometry.errors import FeatureGraphWarning, InputError, Problem
from featuregraph.geometry.formats import check_output_path, validate_document
from featuregraph.geometry.progress import ProgressBar, Stages, progress_bar
from featuregraph.geometry.world import World, trace_columns, world_from_dict
from featuregraph.projection.engines import PHYSICS, engine_for, physics_engine
from featuregraph.projection.forward import ForwardProjection, projection_stages
from featuregraph.projection.pool import worker_count, worker_pool
from featuregraph.projection.sensing import simulate_trace
from featuregraph.runtime import calibrated
from featuregraph.runtime.graphio import FeatureGraph, graph_from_document, require_graph
from featuregraph.runtime.traces import Trace
from featuregraph.worlds import bundled_world_paths, load_world

from .calibration import calibration_block
from .evaluate import evaluate_graph, plot_trial
from .graph import build_graph_document

__all__ = ["compile_graph", "simulate", "evaluate", "graph_world", "MAX_ROLLOUTS",
           "MAX_CURVED_PIECES", "MAX_BACKPROJECTION_CELLS", "BACKPROJECTION_BYTES_PER_CELL",
           "MAX_TRIALS", "ENGINES"]

#: Largest ``rollouts`` / ``chain`` accepted (a million rollouts take days).
MAX_ROLLOUTS = 1_000_000
#: Largest ``curved_pieces``.
MAX_CURVED_PIECES = 64
#: Largest ``backprojection_cells``, and the memory one grid cell costs.
MAX_BACKPROJECTION_CELLS = 1024
BACKPROJECTION_BYTES_PER_CELL = 48
#: Largest ``trials`` per action.
MAX_TRIALS = 10_000
#: Largest seed (numpy's SeedSequence takes any non-negative integer; graphs
#: record it as a JSON integer, kept within 64 bits).
MAX_SEED = 2 ** 63 - 1
#: Physics engines :func:`evaluate` can simulate trials with (the registry's).
ENGINES = tuple(PHYSICS)
_SCHEDULER = re.compile(r"^(tcp|tls|inproc|ucx)://[^\s/:]+(:[0-9]{1,5})?/?$")


class _Arguments:
    """Collects argument problems of one API call, raised together."""

    def __init__(self, function: str):
        self.file, self.problems = f"{function}()", []

    def bad(self, name, message):
        self.problems.append(Problem(self.file, name, message))

    def integer(self, name, value, low, high=None, extra=""):
        if isinstance(value, bool) or not isinstance(value, int):
            self.bad(name, f"must be an integer, got {value!r}")
        elif value < low:
            self.bad(name, f"must be {'positive' if low == 1 else 'non-negative'}, got "
                           f"{value}")
        elif high is not None and value > high:
            self.bad(name, f"{value} is more than the {high} this accepts{extra}")

    def positive(self, name, value):
        if value is None:
            return
        if isinstance(value, bool) or not isinstance(value, (int, float)) or \
                not (math.isfinite(value) and value > 0):
            self.bad(name, f"must be a positive finite number, got {value!r}")

    def actions(self, names, known, owner):
        for name in names or ():
            if name not in known:
                self.bad("actions", f"no action named {name!r} (the {owner} has "
                                    f"{', '.join(known)})")

    def check(self):
        if self.problems:
            raise InputError(self.problems)


def _world(world, function) -> World:
    """A :class:`World` as given, or loaded from a path or a bundled name."""
    if isinstance(world, World):
        return world
    if not isinstance(world, (str, os.PathLike, dict)):
        hint = " (a compiled graph: pass its world, e.g. fg.load_world(name))" \
            if isinstance(world, FeatureGraph) else ""
        raise InputError([Problem(f"{function}()", "world", "must be a World, a world file "
                                  f"or a bundled world's name, got {type(world).__name__}"
                                  + hint)])
    return load_world(world)


def _actions_list(actions, function):
    """``None``, a name, or a list of names -> list of str or None."""
    if actions is None:
        return None
    if isinstance(actions, str):
        return [actions]
    out = list(actions)
    if not all(isinstance(a, str) for a in out):
        raise InputError([Problem(f"{function}()", "actions", "must be action names")])
    return out


def _workers(requested: int) -> int:
    """The workers to use: the request capped at the cores, with a warning."""
    got = worker_count(requested)
    if got < requested:
        warnings.warn(f"workers={requested}: this machine has {got} "
                      f"core{'s' if got > 1 else ''}; using {got}", FeatureGraphWarning,
                      stacklevel=3)
    return got


def _check_compile(world, seed, rollouts, workers, scheduler, actions, chain,
                   backprojection_cells, curved_pieces, calibration_trials):
    args = _Arguments("compile_graph")
    args.integer("calibration_trials", calibration_trials, 0, MAX_TRIALS)
    args.actions(actions, list(world.actions), "world")
    args.integer("rollouts", rollouts, 0, MAX_ROLLOUTS)
    args.integer("seed", seed, 0, MAX_SEED)
    args.integer("workers", workers, 1)
    args.integer("curved_pieces", curved_pieces, 0, MAX_CURVED_PIECES)
    args.integer("chain", chain, 0, MAX_ROLLOUTS)
    grid = ""
    if isinstance(backprojection_cells, int) and backprojection_cells > 0:
        grid = (f": a grid of up to {backprojection_cells ** 2:.3g} cells would need about "
                f"{backprojection_cells ** 2 * BACKPROJECTION_BYTES_PER_CELL / 2 ** 30:.3g} "
                "GiB")
    args.integer("backprojection_cells", backprojection_cells, 0, MAX_BACKPROJECTION_CELLS,
                 grid)
    if scheduler is not None and not (isinstance(scheduler, str) and
                                      _SCHEDULER.match(scheduler)):
        args.bad("scheduler", f"{scheduler!r} is not a scheduler address (tcp://HOST:PORT)")
    args.check()


@contextlib.contextmanager
def _executor(scheduler, workers):
    """``(executor, workers)``: a Dask cluster's executor and thread count for a
    scheduler address, else ``(None, workers)`` (a local process pool)."""
    if scheduler is None:
        yield None, workers
        return
    try:
        from distributed import Client
    except ImportError:
        raise InputError([Problem("compile_graph()", "scheduler", "needs the 'distributed' "
                                  "package: pip install 'featuregraph[dask]'")]) from None
    try:
        client = Client(scheduler, timeout="10s")
    except (OSError, TimeoutError, ValueError, TypeError) as exc:
        raise InputError([Problem("compile_graph()", "scheduler",
                                  f"cannot reach {scheduler}: {exc}")]) from None
    try:
        yield client.get_executor(), max(1, sum(client.nthreads().values()))
    finally:
        client.close()


def _projection_progress(show, stages):
    """ForwardProjection's ``progress_factory`` for ``progress`` (bool): one bar
    per stage, named by ``stages`` (:class:`Stages`), in rollouts (actions for
    the back-projection)."""
    if not show:
        return None

    @contextlib.contextmanager
    def factory(label):
        bar = ProgressBar(stages(label), "action" if label.startswith("back-projection")
                          else "rollout")
        try:
            yield bar
        finally:
            bar.close()
    return factory


def _prepare(world, progress, stages):
    """What the world's engine makes once before its rollouts, with a bar."""
    with progress_bar(progress, stages("contact features"), "piece") as prog:
        engine_for(world).prepare(world, prog)


def compile_graph(world, *, seed=0, rollouts=100, workers=1, scheduler=None, actions=None,
                  progress=False, chain=20, backprojection_cells=64, curved_pieces=0,
                  loss_impacts=False, coarse=False, cspace: CSpace | None = None,
                  calibration_trials=None) -> FeatureGraph:
    """Compile a world into its feature graph (what ``featuregraph compile`` writes).

    C-space manifolds (thesis ch. 8), their measurement models and feature
    partitions (§5.2), fixed/moving and impact nodes, path edges, pi(0), and the
    action edges of Monte-Carlo forward projection (§5.3, Def. 5.2-5.4).

    Parameters
    ----------
    world : World or str or os.PathLike
        A world, or a world file or bundled world's name (:func:`load_world`).
    seed : int
        Root seed; the same seed gives a byte-identical graph whatever
        ``workers``.
    rollouts : int
        Cap on the Monte-Carlo rollouts per action from the start (batches of
        50 stop earlier once no new edge appears); 0: path edges only.
    workers : int
        Local worker processes (capped at the machine's cores, with a warning).
    scheduler : str, optional
        A Dask scheduler address (``tcp://host:port``): the rollouts run there.
    actions : list of str, optional
        Only these actions (default: all the world's, in file order).
    progress : bool
        Progress bars on standard error.
    chain : int
        Rollouts of each action chained from where up to this many rollouts
        of every other action came to rest (0: none).
    backprojection_cells : int
        Grid cells across the box of the back-projection partitions of free
        space (Def. 5.4; planar translating worlds; 0: one free node).
    curved_pieces : int
        Also approximate each curved contact by this many linear models (§9.2).
    loss_impacts : bool
        Also impact nodes on leaving a constraint (stored elastic energy).
    coarse : bool
        Merge nodes sharing all their models (Fig. 5.1's coarse graph).
    cspace : CSpace, optional
        The world's C-space, if already computed (:func:`compute_cspace`).
    calibration_trials : int, optional
        Simulated trials per action run through the observer to measure how
        far its answers can be trusted (the graph's ``calibration`` block,
        :mod:`featuregraph.compiler.calibration`; default
        :data:`~featuregraph.runtime.calibrated.CALIBRATION_TRIALS`, 2; 0:
        none, and none without rollouts).

    Returns
    -------
    FeatureGraph
        Validated against the graph schema and the reader's own checks;
        ``.save(path)`` writes the bytes ``featuregraph compile`` would.

    Raises
    ------
    InputError
        A bad world or argument: every problem (``compile_graph(): rollouts:
        must be non-negative, got -1``).

    Examples
    --------
    >>> import featuregraph as fg
    >>> g = fg.compile_graph("gearshift-maze", rollouts=0, backprojection_cells=0)
    >>> sorted(g.statistics()["nodes_by_kind"])
    ['contact', 'free', 'impact']
    >>> fg.compile_graph("gearshift-maze", rollouts=-1)
    Traceback (most recent call last):
    ...
    featuregraph.geometry.errors.InputError: compile_graph(): rollouts: must be non-negative, got -1
    """
    world = _world(world, "compile_graph")
    actions = _actions_list(actions, "compile_graph")
    if calibration_trials is None:
        calibration_trials = calibrated.CALIBRATION_TRIALS
    _check_compile(world, seed, rollouts, workers, scheduler, actions, chain,
                   backprojection_cells, curved_pieces, calibration_trials)
    workers = _workers(workers)
    stages = Stages((["C-space"] if cspace is None else []) +
                    _projection_stages(world, rollouts, chain, actions, backprojection_cells) +
                    (["calibration trials"] if rollouts > 0 and calibration_trials > 0 else []))
    if cspace is None:
        with progress_bar(progress, stages("C-space"), "step") as prog:
            cspace = compute_cspace(world, progress=prog)
    if rollouts > 0:
        _prepare(world, progress, stages)
    with _executor(scheduler if rollouts > 0 else None, workers) as (executor, workers), \
            worker_pool(workers if executor is None and rollouts > 0 else 1) as pool:
        executor = executor or pool         # one pool: the rollouts', then the trials'
        projection = None
        if rollouts > 0:
            projection = ForwardProjection(world, cspace, seed=seed, rollouts=rollouts,
                                           chain=chain, workers=workers, executor=executor,
                                           progress_factory=_projection_progress(progress,
                                                                                 stages),
                                           actions=actions,
                                           backprojection_cells=backprojection_cells)
        doc = build_graph_document(world, cspace, seed=seed, rollouts=rollouts,
                                   actions=actions, curved_pieces=curved_pieces,
                                   loss_impacts=loss_impacts, coarse=coarse,
                                   projection=projection)
        validate_document(doc, "graph", "(graph output)")
        graph = graph_from_document(doc, "(graph output)")
        if rollouts > 0 and calibration_trials > 0:
            with progress_bar(progress, stages("calibration trials"), "trial") as prog:
                doc["calibration"] = calibration_block(graph, world, cspace,
                                                       calibration_trials, seed=seed,
                                                       progress=prog, executor=executor)
            validate_document(doc, "graph", "(graph output)")
            graph = graph_from_document(doc, "(graph output)")
    return graph


def _projection_stages(world, rollouts, chain, actions, backprojection_cells) -> list:
    """The stages after the C-space that show progress: the engine's
    preparation (where it has one) and the forward projection's."""
    if rollouts <= 0:
        return []
    names = list(world.actions) if actions is None else list(actions)
    return ((["contact features"] if engine_for(world).prepares else []) +
            projection_stages(world, names, chain, backprojection_cells))


def _action_schedule(actions, known):
    """``actions`` as ``[(name, start_s)]`` with every problem found."""
    args = _Arguments("simulate")
    if isinstance(actions, str):
        actions = [actions]
    items = list(actions or [])
    if not items:
        args.bad("actions", "give at least one action name")
        args.check()
    schedule = []
    for k, item in enumerate(items):
        name, start = (item, None) if isinstance(item, str) else tuple(item)
        if start is None:
            start = 0.0 if k == 0 else None
        schedule.append((name, start))
    args.actions([n for n, _ in schedule], known, "world")
    starts = [s for _, s in schedule]
    if any(s is None for s in starts):
        args.bad("actions", f"{len(starts)} actions need a start time for each after the "
                            "first: give (name, start_s) pairs")
    elif any(isinstance(s, bool) or not isinstance(s, (int, float)) or not math.isfinite(s)
             for s in starts):
        args.bad("start_times", f"start times must be finite numbers, got "
                                f"{', '.join(map(repr, starts[1:]))}")
    elif starts[0] != 0:
        args.bad("start_times", f"the first action starts at 0, got {starts[0]!r}")
    elif any(b <= a for a, b in zip(starts, starts[1:])):
        args.bad("start_times", "start times must be positive and increasing")
    args.check()
    return [(n, float(s)) for n, s in schedule]


def _check_simulate(world, seed, duration, graph, explore, hold, engine):
    args = _Arguments("simulate")
    args.positive("duration", duration)
    if engine not in ENGINES:
        args.bad("engine", f"unknown engine {engine!r} (this release has "
                           f"{', '.join(ENGINES)})")
    if isinstance(hold, bool) or not isinstance(hold, (int, float)) or \
            not (math.isfinite(hold) and hold >= 0):
        args.bad("hold", f"must be a number of seconds >= 0, got {hold!r}")
    args.integer("seed", seed, 0, MAX_SEED)
    if explore is not None:
        amp, hz = (tuple(explore) + (None, None))[:2]
        if isinstance(amp, bool) or not isinstance(amp, (int, float)) or \
                not (math.isfinite(amp) and amp > 0):
            args.bad("explore", f"must be a positive length, got {amp!r}")
        if isinstance(hz, bool) or not isinstance(hz, (int, float)) or \
                not (math.isfinite(hz) and hz > 0):
            args.bad("explore_hz", f"must be a positive frequency, got {hz!r}")
    if graph is not None and not isinstance(graph, FeatureGraph):
        args.bad("graph", "must be a FeatureGraph (fg.compile_graph(world) or "
                          f"fg.load_graph(path)), got {type(graph).__name__}")
    elif graph is not None and graph.document["world"] != world.document:
        args.bad("graph", "the graph was compiled from another world (its world block "
                          "differs)")
    args.check()


def simulate(world, actions, *, seed=0, duration=None, graph: FeatureGraph | None = None,
             explore=None, progress=False, cspace: CSpace | None = None,
             hold=0.0, engine="native") -> Trace:
    """A simulated, labelled sensor trace (what ``featuregraph simulate`` writes).

    The body follows the generalized damper (eq. 4.14) under each action in
    turn, in pymunk in the plane and a quasi-static integrator in space (or in
    MuJoCo, ``engine="mujoco"``), sampled at the sensor's rate through a
    ringing spring-damper force sensor with the sensor's noise.

    Parameters
    ----------
    world : World or str or os.PathLike
    actions : str or list
        Action names (one runs at a time, the first from t = 0), or
        ``(name, start_s)`` pairs.
    seed : int
    duration : float, optional
        Seconds; default: until the body has rested 0.3 s after the last
        action began.
    graph : FeatureGraph, optional
        A graph compiled from this world: labels are its node ids (else the
        contact sets).
    explore : (float, float), optional
        ``(amplitude, frequency_hz)`` of the exploratory sinusoid of §9.1.1.
    progress : bool
        A progress bar for the C-space on standard error.
    cspace : CSpace, optional
        The world's C-space, if already computed.
    hold : float
        Seconds the body rests at its start before the first action (a
        recording's stationary lead-in, where ``observe --bias auto`` measures
        the sensor's offset); the action times count from its end.
    engine : str
        The physics (:data:`ENGINES`): ``"native"``, or ``"mujoco"`` (the
        extra ``featuregraph[mujoco]``: the model ``evaluate --engine mujoco``
        builds, the labels from the contacts MuJoCo has in force), so that a
        trace from the second engine can be observed, or learned from, as a
        robot's would.

    Returns
    -------
    Trace
        With ``action`` and ``label`` columns.

    Raises
    ------
    InputError
        Unknown actions, start times that do not increase, a non-positive
        duration, a trace too long to hold (with the estimate).

    Examples
    --------
    >>> import featuregraph as fg
    >>> tr = fg.simulate("point-hole", ["down"], seed=1, duration=0.2)
    >>> tr.columns
    ('t', 'x', 'y', 'fx', 'fy', 'action', 'label')
    >>> len(tr["fy"]) == len(tr) == 200
    True
    """
    world = _world(world, "simulate")
    schedule = _action_schedule(actions, list(world.actions))
    _check_simulate(world, seed, duration, graph, explore, hold, engine)
    physics = physics_engine(engine, world)
    if cspace is None:
        with progress_bar(progress, "C-space", "step") as prog:
            cspace = compute_cspace(world, progress=prog)
    tr = simulate_trace(world, cspace, schedule, seed=seed, duration=duration,
                        graph_doc=None if graph is None else graph.document,
                        explore=None if explore is None else tuple(float(v) for v in explore),
                        hold=float(hold), engine=physics)
    pos, frc = trace_columns(world.document)
    return Trace(tr["t"], tr["position"], tr["force"], list(tr["action"]), list(tr["label"]),
                 position_columns=tuple(pos), force_columns=tuple(frc))


def graph_world(graph: FeatureGraph) -> World:
    """The world a graph was compiled from, rebuilt from its embedded block.

    Mesh paths are resolved next to the bundled world of the same name and
    document, else next to the graph's file (the working folder for a graph
    compiled in memory).

    Examples
    --------
    >>> import featuregraph as fg
    >>> g = fg.compile_graph("point-hole", rollouts=0, backprojection_cells=0)
    >>> graph_world(g).name
    'point-hole'
    """
    doc = graph.document["world"]
    bundled = bundled_world_paths().get(doc.get("name"))
    if bundled is not None:
        w = load_world(bundled)
        if w.document == doc:
            return w
    file = "(graph)" if graph.path is None else str(graph.path)
    folder = Path.cwd() if graph.path is None else Path(graph.path).resolve().parent
    try:
        return world_from_dict(doc, file=file, folder=folder)
    except InputError as exc:
        raise InputError([Problem(p.file, f"world.{p.path}", p.message +
                                  (f" (mesh paths of a graph's world are looked up next to "
                                   f"the graph file, in {str(folder)!r})"
                                   if ".mesh" in p.path else ""))
                          for p in exc.problems]) from None


def evaluate(graph: FeatureGraph, trials, *, actions=None, context_free=False, seed=0,
             engine="native", duration=None, picture=None, progress=False,
             observer_options=None) -> dict:
    """Simulated trials through the observer: the evaluation report.

    Each trial simulates one action from the world's start (:func:`simulate`,
    labelled with the graph's nodes) and runs a fresh :class:`Observer` over
    it; the report scores the observer's most probable node against the truth
    per sample (§9.1, §9.2).

    Parameters
    ----------
    graph : FeatureGraph
    trials : int
        Trials per action (at most :data:`MAX_TRIALS`).
    actions : list of str, optional
        Only these actions (default: all the graph's).
    context_free : bool
        Also score the context-free baseline (every node may follow every
        node, uniform start; §7.3.2).
    seed : int
    engine : str
        The physics engine of the trials: ``"native"`` (pymunk in the plane,
        the quasi-static damper in space) or ``"mujoco"`` (the extra
        ``featuregraph[mujoco]``: :mod:`featuregraph.projection.mujoco_engine`,
        every world kind).
    duration : float, optional
        Seconds per trial (default: until the body rests).
    picture : str or os.PathLike, optional
        Also draw the first trial in the layout of Fig. 9.1 to this file.
    progress : bool
        A progress bar on standard error.
    observer_options : dict, optional
        Passed to every :class:`Observer`.

    Returns
    -------
    dict
        The ``evaluate`` JSON report (schema ``evaluation.schema.json``):
        ``trials``, ``accuracy`` (fraction of samples labelled correctly),
        ``accuracy_up_to_equal_models``, ``per_action``, ``confusion``,
        ``final_node_correct``, ``sequences_correct``, ... .

    Examples
    --------
    >>> import featuregraph as fg
    >>> g = fg.compile_graph("point-hole", rollouts=0, backprojection_cells=0)
    >>> report = fg.evaluate(g, 1, actions=["down"], duration=0.3, seed=2)
    >>> report["trials"], 0.0 <= report["accuracy"] <= 1.0
    (1, True)
    """
    require_graph(graph, "evaluate")
    args = _Arguments("evaluate")
    args.integer("trials", trials, 1, MAX_TRIALS, " trials per action")
    args.integer("seed", seed, 0, MAX_SEED)
    actions = _actions_list(actions, "evaluate")
    args.actions(actions, graph.actions, "graph")
    args.positive("duration", duration)
    if engine not in ENGINES:
        args.bad("engine", f"unknown engine {engine!r} (this release has "
                           f"{', '.join(ENGINES)})")
    args.check()
    if picture is not None:
        from .plots import picture_suffixes         # (matplotlib: only for a picture)
        check_output_path(picture, picture_suffixes(), "picture")
    world = graph_world(graph)
    sim_engine = physics_engine(engine, world)
    stages = Stages(["C-space"] + (["contact features"] if engine_for(world).prepares else [])
                    + ["trials"])
    with progress_bar(progress, stages("C-space"), "step") as prog:
        cs = compute_cspace(world, progress=prog)
    _prepare(world, progress, stages)
    with progress_bar(progress, stages("trials"), "trial") as prog:
        report, typical = evaluate_graph(graph, world, cs, trials, seed=seed,
                                         actions=actions, context_free=context_free,
                                         duration=duration, progress=prog,
                                         observer_options=observer_options,
                                         engine=sim_engine)
    report["engine"] = engine
    if picture is not None:
        plot_trial(typical, str(picture), {nid: n.label for nid, n in graph.nodes.items()},
                   (world.kind.position_columns, world.kind.force_columns))
        report["picture"] = str(picture)
    validate_document(report, "evaluation", "(evaluation report)")
    return report

