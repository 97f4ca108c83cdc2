"""The ``featuregraph`` command line (verbs and exit codes fixed in CONTRACT.md).

Exit codes: 0 done; 2 bad input (one line per problem on stderr: file, field
path, what is wrong; no traceback; no partial output file); 1 internal error.
Set ``FEATUREGRAPH_DEBUG=1`` to see the traceback of an internal error.
"""

from __future__ import annotations

import argparse
import os
import sys
import traceback
from pathlib import Path

from featuregraph.geometry.errors import FeatureGraphError, InputError, Problem

__all__ = ["main", "build_parser", "resolve_world"]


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


def _check_output(out: str | None):
    if out and out != "-":
        parent = Path(out).resolve().parent
        if not parent.is_dir():
            raise InputError([Problem(out, "(file)", "the output folder does not exist")])


class _progress_bar:
    """Context manager giving a ``progress(done, total)`` callback drawing a tqdm
    bar on stderr (``None`` when quiet)."""

    def __init__(self, quiet, desc):
        self.quiet, self.desc, self.bar = quiet, desc, None

    def __enter__(self):
        if self.quiet:
            return None

        def progress(done, total):
            if self.bar is None:
                from tqdm import tqdm
                self.bar = tqdm(total=total, desc=self.desc, file=sys.stderr, leave=False)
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
    with _progress_bar(args.quiet, "C-space slices") as progress:
        cs = compute_cspace(world, progress=progress)
    _emit(dumps_document(cs.to_json()), args.output)
    if not args.quiet:
        counts = cs.counts()
        sys.stderr.write(f"{world.name}: {counts['manifolds']} manifolds "
                         f"({', '.join(f'{v} {k}' for k, v in counts.items() if k not in ('manifolds', 'adjacency'))}), "
                         f"{counts['adjacency']} adjacencies, {cs.stats['seconds']:.2f} s\n")
    return 0


def cmd_plot(args):
    from featuregraph.compiler.plots import plot_cspace
    if args.what != "cspace":
        raise InputError([Problem(args.what, "(argument)", "unknown picture; try 'cspace'")])
    if not args.output:
        raise InputError([Problem("-o", "(argument)", "plot needs -o FILE.png")])
    _check_output(args.output)
    world = resolve_world(args.world)
    plot_cspace(world, args.output, theta=args.theta)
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
    pl = sub.add_parser("plot", help="pictures (PNG/SVG/PDF by the file's extension)")
    pl.add_argument("what", choices=["cspace"], help="cspace: the C-space slice of a world")
    pl.add_argument("world", metavar="WORLD")
    pl.add_argument("-o", "--output", metavar="FILE", required=True)
    pl.add_argument("--theta", type=float, default=None,
                    help="orientation of the slice for a rotating polygon (radians)")
    pl.set_defaults(func=cmd_plot)
    return p


def main(argv=None) -> int:
    """Entry point of the ``featuregraph`` console script."""
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return int(args.func(args) or 0)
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
