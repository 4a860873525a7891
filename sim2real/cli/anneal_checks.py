"""Checks of ``sim2real anneal``'s flags that depend on each other or on the task: what
CMA-ES takes and refuses, and what ``--copies`` and ``--control-dt`` need. Each raises a
ConfigError (exit 2) before the run directory is made."""

from __future__ import annotations

import argparse

from sim2real.errors import ConfigError


def check_copies(args: argparse.Namespace) -> None:
    """--copies needs --randomize and a task with a [randomize] section to take them from
    (checked before the run directory is made)."""
    if args.copies is None:
        return
    if not args.randomize:
        raise ConfigError(f"--copies {args.copies} sets --randomize's copies; add --randomize")
    from sim2real.characters import character_dir
    from sim2real.config import load_task
    from sim2real.sim.character import with_randomize_copies

    with_randomize_copies(load_task(character_dir(args.character)), args.copies)


def check_control_dt(args: argparse.Namespace) -> None:
    """--control-dt must be a multiple of the task's sim_dt (checked before the run
    directory is made)."""
    if args.control_dt is None:
        return
    from sim2real.characters import character_dir
    from sim2real.config import load_task
    from sim2real.sim.character import with_control_dt

    with_control_dt(load_task(character_dir(args.character)), args.control_dt, "--control-dt")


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
