"""A tuning command before Hydra runs it: ``+tune=NAME`` for any controller preset, its
check, and ``+tune=all``."""

from __future__ import annotations

from ..compose import CONF_DIR, compose_plain, conf_composer
from ..config import ConfigError, compile_check, validate
from .protocol import RESERVED, SWEEPER, tune_config
from .space import check_inside, search_space
from .trial import train_overrides

ALL = "all"
PROTOCOL = "protocol"


def tune_names() -> list[str]:
    """The controllers ``+tune=all`` tunes: every controller preset Hydra finds (conf/'s, an
    installed loop package's), not the tuned ones."""
    return [n for n in conf_composer().source.group_options("controller") if not n.startswith("tuned/")]


def tune_choice(argv: list[str]) -> str | None:
    """The NAME of a ``+tune=NAME`` (or ``tune=NAME``) in ``argv``, else None."""
    for a in argv:
        key, sep, value = a.partition("=")
        if sep and key.lstrip("+") == "tune":
            return value
    return None


def study_argv(argv: list[str]) -> list[str]:
    """``argv`` of ``+tune=NAME`` as Hydra runs it: conf/tune/NAME.yaml where there is one (it
    includes the protocol and selects the preset), else the protocol and ``controller=NAME``;
    the study's sweeper unless the command selects one. ConfigError for a NAME that is not a
    controller preset."""
    name = tune_choice(argv)
    rest = [a for a in argv if tune_choice([a]) is None]
    if name in (None, PROTOCOL):
        head = [] if name is None else [f"+tune={PROTOCOL}"]
    elif (CONF_DIR / "tune" / f"{name}.yaml").is_file():
        head = [f"+tune={name}"]
    else:
        presets = conf_composer().source.group_options("controller")
        if name not in presets:
            raise ConfigError("tune", name, f"not a controller preset; allowed: all, {', '.join(presets)}")
        head = [f"+tune={PROTOCOL}", f"controller={name}"]
    if not any(a.partition("=")[0].lstrip("+~") == "hydra/sweeper" for a in rest):
        rest.append(SWEEPER)
    return [*head, *rest]


def for_each(argv: list[str], name: str) -> list[str]:
    """``argv`` of ``+tune=all`` with ``+tune=name`` instead."""
    return [f"+tune={name}" if tune_choice([a]) == ALL else a for a in argv]


def validate_study(overrides: list[str]) -> int:
    """Check a tuning command before it starts; return the number of trials.

    Every training run's config is validated, with every gain at its default and at both ends
    of its range, and the controller's engine compiled; the command line may not sweep (the
    sampler chooses the gains) nor set a key that the training set fixes."""
    for o in conf_composer().parse(list(overrides)):
        key = o.key_or_group.lstrip("+~")
        if o.is_sweep_override():
            raise ConfigError(key, o.input_line.split("=", 1)[-1],
                              "a tuning study sweeps the gains its loops declare; no other sweep here")
        if key.startswith("hydra.sweeper.params"):
            raise ConfigError(key, o.input_line.split("=", 1)[-1],
                              "the search space is declared by the loops' parameter dataclasses (search=...)")
        if key in RESERVED or key.startswith(tuple(f"{k}." for k in RESERVED)):
            raise ConfigError(key, o.input_line.split("=", 1)[-1],
                              "set by the training set (tune.train.scenarios and seeds)")
    cfg = compose_plain(overrides)
    tc = tune_config(cfg)
    space = search_space(cfg)
    check_inside(cfg, space)  # the preset's gains: the default is a point of the space
    runs = tc.train_runs
    for i, (_, extra, seed) in enumerate(runs):
        run_cfg, _ = validate(compose_plain(train_overrides(overrides, extra, seed)))
        if i == 0:
            compile_check(run_cfg)  # the controller's engine, compiled once here, loaded by the trials
    _, extra, seed = runs[0]
    for key, g in space.items():
        for value in (g.low, g.high):
            validate(compose_plain(train_overrides([*overrides, f"{key}={value!r}"], extra, seed)))
    return tc.n_trials
