"""``rltops learn`` and ``rltops run``: learn a goal's behaviours, then execute them greedily."""

from __future__ import annotations

import argparse
import contextlib
import sys
from pathlib import Path
from typing import Any

from rltops.cli.args import (
    add_backend_options,
    add_setting_flag,
    add_setting_flags,
    add_tensorboard_option,
    backend_options,
    check_size,
    given_settings,
    goal_name,
    natural,
    positive,
)
from rltops.errors import CommandLineError, UsageError


def _config(args: argparse.Namespace) -> Any:
    from rltops.exec import ExecutorConfig
    from rltops.exec.settings import LEARNING

    try:
        return ExecutorConfig(**given_settings(args, LEARNING))
    except CommandLineError:
        raise
    except UsageError as exc:  # settings that do not go together (a learner's parameters)
        raise CommandLineError(str(exc)) from None


def register(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    """Add ``rltops learn`` and ``rltops run``, which share the learning options."""
    p = sub.add_parser(
        "learn",
        help="learn the behaviours of a goal's TR-tree",
        description="Plan the goal's TR-tree and learn its TOPs' Q-modules over many trials and runs.",
    )
    p.add_argument("file", metavar="FILE", help="a .tops domain with an environment line")
    p.add_argument("--goal", help="goal name (optional when the domain has one goal)")
    add_setting_flags(p, "learning", "LEARNING")
    g = p.add_argument_group("runs and files")
    from rltops.exec.settings import STUDY

    for s in STUDY:
        add_setting_flag(g, s)
    add_backend_options(g)
    g.add_argument("--load", metavar="DIR", help="re-use Q-modules saved by --save")
    g.add_argument("--save", metavar="DIR", help="save each run's Q-modules in DIR/run-NNN")
    g.add_argument("--out", metavar="DIR", help="write trials.csv, summary.json and curve.png")
    g.add_argument(
        "--traces",
        metavar="FILE.jsonl",
        help="write each run's successful TOP executions, the labelled atoms where each started "
        "and ended, as a trace file for `rltops induce` (docs/induce.md)",
    )
    g.add_argument(
        "--no-eval", action="store_true", help="skip the greedy evaluation after learning"
    )
    g.add_argument(
        "--eval-episodes",
        type=natural,
        metavar="N",
        help="--goal mission: greedy episodes on new seeds after learning (default 100), "
        "written to --out's eval.json",
    )
    add_tensorboard_option(g)
    p.set_defaults(func=run_learn)

    r = sub.add_parser(
        "run",
        help="execute learnt behaviours greedily",
        description="Follow the TR-tree and each TOP's greedy action; print the path and the active TOPs.",
    )
    r.add_argument("file", metavar="FILE")
    r.add_argument("--goal", help="goal name (optional when the domain has one goal)")
    r.add_argument(
        "--load", metavar="DIR", required=True, help="a Q-library folder (or a run-NNN one)"
    )
    r.add_argument(
        "--run", type=natural, default=0, help="which run-NNN library under DIR (default 0)"
    )
    r.add_argument("--start", help="start cell 'x,y' (gridworld) or state index; default: random")
    r.add_argument("--seed", type=natural, default=0, help="seed for the random start (default 0)")
    r.add_argument("--max-steps", type=positive, default=1000, help="give up after this many steps")
    r.add_argument(
        "--trq",
        action=argparse.BooleanOptionalAction,
        default=None,
        help="follow TRQ's goal-specific values (default: when the library holds them for the goal)",
    )
    r.add_argument("--gui", action="store_true", help="hexapod: watch in a PyBullet window")
    r.add_argument(
        "--video",
        metavar="PATH",
        help="film the run as a .gif (or .mp4 with ffmpeg): the world beside its TR-tree, the "
        "active node highlighted (gridworld, Gymnasium worlds with rgb_array frames, hexapod)",
    )
    r.set_defaults(func=run_run)


def library_matches(domain: Any, library: Any, where: Any) -> int:
    """How many of ``library``'s Q-modules are for TOPs of ``domain`` in its world (said on
    stdout when some are); a library saved for another domain matches none."""
    from rltops.learning import environment_text

    env = environment_text(domain.environment)
    hits = library.matching((t.name for t in domain.tops), env)
    if hits:  # none: the caller refuses or warns, naming the library
        print(f"{where}: {len(hits)} of {len(library)} Q-module(s) match TOPs of {domain.name}")
    return len(hits)


def _check_outputs(args: argparse.Namespace, held: contextlib.ExitStack) -> None:
    """Every folder ``learn`` writes, made and checked writable before any learning
    (``--out``'s lock entered into ``held``)."""
    from rltops.fileio import folder_lock, remove_leftovers, writable_folder

    if args.traces is not None:
        from rltops.fileio import writable_file

        writable_file(args.traces, "--traces")
    for option, value in (("--out", args.out), ("--save", args.save)):
        if value is not None:
            for marker in ("experiment.toml", "sweep.toml"):  # never mixed into a study
                if (Path(value) / marker).is_file():
                    raise UsageError(
                        f"{option} {value} holds an experiment's or a sweep's results "
                        f"({marker}); use another {option}"
                    )
            writable_folder(value, option)
            if option == "--out":  # held until the outputs are written: a second writer refused
                held.enter_context(folder_lock(value, option))
                remove_leftovers(value, depth=0)  # what a learn killed mid-write left


def run_learn(args: argparse.Namespace) -> int:
    """``rltops learn``: learn the goal's TOPs' Q-modules and write the outputs (the ``--out``
    folder locked from its check to its last file; ``--save``'s is locked by the study)."""
    with contextlib.ExitStack() as held:
        return _learn(args, held)


def _library_to_load(load_from: str | None, domain: Any) -> str | None:
    """``--load``'s folder, said how many of its first library's Q-modules match the domain;
    ``None`` (and a loud warning) when none does: learning then starts from zero tables."""
    from rltops.learning import QLibrary
    from rltops.studies import library_dir

    if load_from is None:
        return None
    base = Path(load_from)
    first = base if (base / "manifest.json").exists() else library_dir(base, 0)
    if (first / "manifest.json").exists() and not library_matches(
        domain, QLibrary.load(first), first
    ):
        print(
            f"WARNING: none of the Q-modules in {first} is for a TOP of {domain.name} in its "
            "world (saved for another domain?): learning starts from zero tables",
            file=sys.stderr,
        )
        return None  # as it says: none of its modules is adopted
    return load_from


def _learn(args: argparse.Namespace, held: contextlib.ExitStack) -> int:
    """:func:`run_learn` once its folder locks can be held (in ``held``)."""
    from rltops.exec.settings import STUDY
    from rltops.lang import load
    from rltops.studies import learn, write_outputs

    backend, address = backend_options(args)
    study = {s.name: s.default for s in STUDY} | given_settings(args, STUDY)
    check_size(study["runs"], study["trials"])
    domain = load(args.file)
    for warning in domain.warnings:  # path:line:col: warning: …, as `check` shows them
        print(warning.render(), file=sys.stderr)
    if args.goal == "mission" and all(g.name != "mission" for g in domain.goals):
        from rltops.cli.mission_run import run_missions  # each episode's own mission

        if args.traces is not None:
            raise CommandLineError("--traces is for one goal's learning, not --goal mission")

        _check_outputs(args, held)
        return run_missions(args, domain, study)
    if args.eval_episodes is not None:
        raise CommandLineError("--eval-episodes is for --goal mission")
    goal = goal_name(domain, args.goal)
    config = _config(args)
    _check_outputs(args, held)
    load_from = _library_to_load(args.load, domain)
    result = learn(
        domain,
        goal,
        config,
        trials=study["trials"],
        runs=study["runs"],
        seed=study["seed"],
        jobs=args.jobs,
        load=load_from,
        save=args.save,
        keep_libraries=False,
        evaluate=not args.no_eval,
        backend=backend,
        address=address,
        tensorboard=args.tensorboard,
        traces=args.traces is not None,
    )
    summary = result.summary()
    n = summary["runs"]
    if n:
        print(
            f"{domain.name} goal {goal}: {n} run(s) × {study['trials']} trials with {config.learner}"
            f"{' (monolithic)' if config.monolithic else ''}{' (concurrent)' if config.concurrent else ''}"
            f" in {result.seconds:.1f} s"
        )
        from rltops.studies.metrics import FIRST

        shown = min(FIRST, study["trials"])  # the first and last 20, or every trial of fewer
        print(
            f"  steps: first {shown} trials {summary['first_20_mean']:.0f}"
            f" ± {summary['first_20_se']:.0f} (s.e.), all {summary['steps_mean']:.0f},"
            f" last {shown} trials mean length {summary['last_20_mean_length']:.1f}"
        )
        if summary["capped_trials"]:
            print(f"  {summary['capped_trials']} trial(s) hit the step cap of {config.step_cap}")
        _warn_all_capped(result, config.step_cap, args.file)
        if "greedy_states" in summary:
            print(
                f"  greedy: reached the goal from {summary['greedy_reached_mean']:.1f} of "
                f"{summary['greedy_states']} states (mean over runs), path/BFS length ratio "
                f"{summary['greedy_ratio']:.2f}"
            )
        if "held_out_episodes" in summary:
            length = summary["held_out_mean_length"]
            shown = f", mean length {length:.1f}" if length is not None else ""
            print(
                f"  greedy: reached the goal from {summary['held_out_reached_mean']:.1f} of "
                f"{summary['held_out_episodes']} held-out starts (mean over runs){shown}"
            )
    if result.contradictions:
        from rltops.studies.contradictions import render_report

        count = len(result.contradictions)
        print(f"  {count} contradiction(s) between the executions and the domain:")
        print(render_report(result.contradictions))
    if args.save and n:
        print(f"  Q-modules saved in {args.save}/run-NNN")
    if args.out and n:
        from rltops.studies.jobs import interrupts_deferred

        with interrupts_deferred():  # the files agree with each other: written together
            files = write_outputs(result, args.out)
        print("  wrote " + ", ".join(str(f) for f in files))
    if args.traces and n:
        _write_traces(args.traces, result)
    if result.interrupted:
        kept = f"; kept {n} finished run(s)" + (f" in {args.out}" if args.out and n else "")
        print(f"interrupted{kept}", file=sys.stderr)
        return 130
    return 0


def _write_traces(path: str, result: Any) -> None:
    """``--traces``: the runs' successful TOP executions as a trace file, and what was left out."""
    from rltops.studies.run_traces import write_run_traces

    found = write_run_traces(path, result)
    left = []
    if found.failures:
        left.append(f"{found.failures} failed")
    if found.interrupted:
        left.append(f"{found.interrupted} interrupted")
    out = f"; left out {' and '.join(left)}" if left else ""
    print(
        f"  wrote {path}: {len(found.traces)} traces (distinct successful TOP executions of "
        f"{found.runs} run(s), {found.successes} executions{out})"
    )


def run_run(args: argparse.Namespace) -> int:
    """``rltops run``: follow the tree with the learnt modules' greedy actions."""
    import numpy as np

    from rltops.envs import TabularEnv, TextPicture, is_continuous, make_environment
    from rltops.exec import ExecutorConfig, PlanExecutor
    from rltops.lang import load
    from rltops.learning import QLibrary
    from rltops.studies import library_dir

    domain = load(args.file)
    goal = goal_name(domain, args.goal)
    base = Path(args.load)
    folder = base if (base / "manifest.json").exists() else library_dir(base, args.run)
    if not (folder / "manifest.json").exists():  # a FIFO there: QLibrary.load says so
        raise UsageError(f"no Q-library at {base} (nor {folder})")
    library = QLibrary.load(folder)
    if not library_matches(domain, library, folder):
        raise UsageError(
            f"{folder}: none of its Q-modules is for a TOP of {domain.name} in its world "
            "(saved for another domain?): there is nothing to run"
        )
    if getattr(args, "video", None):
        from rltops.fileio import writable_file

        writable_file(args.video, "--video")
    if domain.environment is not None and domain.environment.name == "hexapod":
        from rltops.envs.hexapod import pybullet_available

        if not pybullet_available():
            raise UsageError("the hexapod needs pybullet: pip install 'rltops[hexapod]'")
        from rltops.cli.hexapod_run import run_greedy

        return run_greedy(args, domain, goal, library)
    if getattr(args, "gui", False):
        raise UsageError("--gui is for the hexapod environment")
    video = getattr(args, "video", None)
    if video:
        from rltops.cli.video_run import film_path, filmed_environment

        env = filmed_environment(domain, video)
    else:
        env = make_environment(domain)
    if library.networks():  # neural modules (--learner dqn): any world they were learnt in
        from rltops.cli.neural_run import run_neural

        return run_neural(args, domain, goal, library, env)
    if is_continuous(env):
        from rltops.cli.continuous_run import run_continuous

        return run_continuous(args, domain, goal, library, env)
    if not isinstance(env, TabularEnv):
        raise UsageError(f"`rltops run` needs a tabular environment; {domain.environment} is not")
    trq = args.trq if args.trq is not None else goal in library.goals
    executor = PlanExecutor(
        domain, goal, env, ExecutorConfig(epsilon=0.0, trq=trq), library=library, rng=args.seed
    )
    if args.start is None:
        start = env.state_index(
            env.reset(np.random.default_rng(args.seed), avoid=executor.goal.condition)
        )
    else:
        start = _start_state(env, args.start)
    path = executor.greedy_path(start, max_steps=args.max_steps)
    filmed = film_path(video, domain, env, executor, path) if video else None
    if isinstance(env, TextPicture):
        print(env.render(path.states))
    xy = getattr(env, "xy", None)
    for i, (s, top) in enumerate(zip(path.states, path.tops, strict=False)):
        where = xy(s) if callable(xy) else s
        print(f"{i:4d}  {where}  {top}")
    status = "reached the goal" if path.reached else "did NOT reach the goal"
    dist = executor.goal_distances()
    shortest = f" (shortest path: {dist[start]} steps)" if dist and dist[start] >= 0 else ""
    how = " with TRQ's goal-specific values" if trq else ""
    print(f"{path.length} steps{how}: {status} {goal}{shortest}")
    if filmed is not None:
        filmed.write()
    return 0 if path.reached else 1


def _warn_all_capped(result: Any, cap: int, path: str) -> None:
    """A warning when every trial of a run ran to the step cap: the learning saw no goal."""
    runs = [r.run for r in result.runs if r.trials and all(t.capped for t in r.trials)]
    if not runs:
        return
    which = "every run" if len(runs) == len(result.runs) else f"run(s) {', '.join(map(str, runs))}"
    print(
        f"rltops: warning: every trial of {which} hit the step cap of {cap:,}: the goal is "
        "likely unreachable from the start states (a goal room sealed off in the layout, or "
        "a layout that does not match the domain), or the cap is too low for the world; "
        f"`rltops check --env {path}` checks the layout against the goals",
        file=sys.stderr,
    )


def _start_state(env: Any, text: str) -> int:
    if "," in text:
        state_at = getattr(env, "state_at", None)
        if not callable(state_at):
            raise UsageError("--start x,y needs a grid environment")
        try:
            x, y = (int(v) for v in text.split(","))
        except ValueError:
            raise CommandLineError(f"--start: expected x,y, not {text!r}") from None
        return int(state_at(x, y))
    try:
        s = int(text)
    except ValueError:
        raise CommandLineError(f"--start: expected x,y or a state index, not {text!r}") from None
    if not 0 <= s < env.n_states:
        raise UsageError(f"--start: state {s} is outside 0..{env.n_states - 1}")
    return s
