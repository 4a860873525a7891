"""Checks of ``sim2real anneal``'s flags that depend on each other or on the task: what
CMA-ES takes and refuses, and what ``--copies`` and ``--control-dt`` need. Each raises a
ConfigError (exit 2) before the run directory is made."""

from __future__ import annotations

import argparse

from sim2real.errors import ConfigError


def check_task_overrides(args: argparse.Namespace) -> None:
    """--copies needs --randomize and a task with a [randomize] section to take them from;
    --control-dt must be a multiple of the task's sim_dt. The task.toml is read once, and
    only when one of them is given (checked before the run directory is made)."""
    if args.copies is not None and not args.randomize:
        raise ConfigError(f"--copies {args.copies} sets --randomize's copies; add --randomize")
    if args.copies is None and args.control_dt is None:
        return
    from sim2real.characters import character_dir
    from sim2real.config import load_task
    from sim2real.sim.character import with_control_dt, with_randomize_copies

    config = load_task(character_dir(args.character))
    if args.copies is not None:
        with_randomize_copies(config, args.copies)
    if args.control_dt is not None:
        with_control_dt(config, args.control_dt, "--control-dt")


def check_optimizer_flags(args: argparse.Namespace) -> None:
    """--optimizer cma takes none of the annealer's flags; pycma must be installed;
    --step-floor is --optimizer adaptive's."""
    if args.step_floor is not None and args.optimizer != "adaptive":
        raise ConfigError(
            f"--step-floor bounds --optimizer adaptive's step factors; add --optimizer "
            f"adaptive or drop it (--optimizer is {args.optimizer!r})"
        )
    if args.optimizer != "cma":
        if args.sigma0 is not None:
            raise ConfigError(
                f"--sigma0 is CMA-ES's step size; add --optimizer cma or drop it (--optimizer "
                f"is {args.optimizer!r})"
            )
        return
    annealer_only = {
        "--chains": args.chains != 1,
        "--t-initial": args.t_initial is not None,
        "--t-final": args.t_final is not None,
        "--rate": args.rate is not None,
        "--moves": args.moves is not None,
        "--fitness-scale": args.fitness_scale is not None,
    }
    given = [flag for flag, set_ in annealer_only.items() if set_]
    if given:
        raise ConfigError(
            f"--optimizer cma: {', '.join(given)} belong to the annealer; drop them "
            "(--iterations and --popsize set CMA-ES's budget)"
        )
    from sim2real.optim.cmaes import import_cma

    import_cma()
