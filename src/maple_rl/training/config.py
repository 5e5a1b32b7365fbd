"""Typed training configs, the named presets, and `key=value` overrides with typed parsing."""

from __future__ import annotations

import copy
import dataclasses
import json
import types
import typing
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from maple_rl.errors import UserError
from maple_rl.learner import SACConfig
from maple_rl.sim.affordance import FORMULAS
from maple_rl.sim.env import CLUTTER_LEVELS, HORIZON_UNITS, SIM_PATHS
from maple_rl.sim.registry import task_names
from maple_rl.sim.tasks.base import REWARD_MULTIPLIER_SETS

BUDGET_UNITS = ("steps", "primitives")
SHAPING_ON = ("action", "policy")
DEVICES = ("auto", "cpu", "cuda")
# Keys of config.json that record where the run was made, not how: not config fields.
RUN_INFO_KEYS = ("maple_rl_version", "platform")
# Fields of older versions, read as today's: renamed ones under their new names (in config.json files
# and overrides, such as a sweep manifest's), retired ones dropped from config.json files (a run's
# torch threads were always torch_threads's, which overrode sac.num_threads).
RENAMED_FIELDS = {"async_collection": "pipelined_collection"}
RETIRED_FIELDS = ("sac.num_threads",)
# Fields older config.json files lack, with the value their runs had (so reports group old and new runs).
ADDED_FIELDS = {"sac.kernels": "auto"}


def _check_choice(name: str, value: Any, valid: tuple[str, ...]) -> None:
    """Raise a UserError naming the field `name` unless `value` is one of `valid`."""
    if value not in valid:
        raise UserError(f"{name} must be one of {', '.join(valid)}, got {value!r}")


@dataclass
class EnvConfig:
    """The environment options of the contract (`maple_rl.make(task, **options)`)."""

    task: str = "lift"
    primitives: tuple[str, ...] | None = None  # None: the task's default primitives
    horizon: int = 150
    horizon_unit: str = "steps"  # "steps" (low-level, the original code) or "primitives" (the thesis)
    reward_scale: float = 5.0
    affordance_penalty: float = 15.0
    affordance_formula: str = "maple"  # "maple" or "thesis"
    reward_multipliers: str = "maple"  # "maple", "robosuite" or "uniform"
    clutter: str = "none"  # "none", "low" or "high"
    sim_path: str | None = None  # "fast", "robosuite", or None: the environment's default

    def options(self) -> dict[str, Any]:
        """Keyword options for `maple_rl.make(self.task, **options)`."""
        options = dataclasses.asdict(self)
        del options["task"]
        if options["sim_path"] is None:
            del options["sim_path"]
        return options

    def __post_init__(self) -> None:
        if self.task not in task_names():
            raise UserError(f"unknown task {self.task!r} (env.task); valid tasks: {', '.join(task_names())}")
        _check_choice("env.horizon_unit", self.horizon_unit, HORIZON_UNITS)
        _check_choice("env.affordance_formula", self.affordance_formula, FORMULAS)
        _check_choice("env.reward_multipliers", self.reward_multipliers, REWARD_MULTIPLIER_SETS)
        _check_choice("env.clutter", self.clutter, CLUTTER_LEVELS)
        if self.sim_path is not None:
            _check_choice("env.sim_path", self.sim_path, SIM_PATHS)


@dataclass
class PriorConfig:
    """Prior knowledge (thesis chapter 5): where the primitive sequence comes from and how it is used."""

    sequence: str | None = None  # e.g. "grasp, reach, release"
    file: str | None = None  # a YAML/JSON description file
    gestures: str | None = None  # a gesture recording to classify into a sequence
    alpha_o: float = 4.0  # observation scale of the shaping reward (eq. 5.1)
    shaping: bool = True  # add alpha_o * cos(x, o_p(t)) to the reward
    # x: "action", the executed primitive's one-hot (the thesis's SkillController saw only the action),
    # or "policy", the task policy's softmax before the primitive was drawn (independent of the action)
    shaping_on: str = "action"
    as_input: bool = True  # append o_p(t) to the observation

    def __post_init__(self) -> None:
        _check_choice("prior.shaping_on", self.shaping_on, SHAPING_ON)
        given = [name for name in ("sequence", "file", "gestures") if getattr(self, name) is not None]
        if len(given) > 1:
            raise UserError(f"give one prior source, not {' and '.join('prior.' + n for n in given)}")

    @property
    def enabled(self) -> bool:
        """Whether a prior-knowledge source is configured."""
        return any(source is not None for source in (self.sequence, self.file, self.gestures))


@dataclass
class TrainConfig:
    """Everything a training run needs; `config.json` in the run directory is its `asdict`."""

    env: EnvConfig = field(default_factory=EnvConfig)
    sac: SACConfig = field(default_factory=SACConfig)
    prior: PriorConfig = field(default_factory=PriorConfig)
    preset: str = "maple"  # the preset this config started from (names the run directory)
    seed: int = 0
    # The original code runs range(num_epochs + 1): 1001 is its loop for num_epochs 1000, whose last
    # epoch (1000) is evaluated.
    epochs: int = 1001
    budget_unit: str = "steps"  # what warm-up/exploration/eval budgets count: low-level steps or primitives
    warmup_steps: int = 30_000  # collected with the initial (untrained) policy before epoch 0
    expl_steps_per_epoch: int = 3_000
    updates_per_epoch: int = 1_000
    eval_every: int = 10  # evaluate on epochs divisible by this (epoch 0 included)
    eval_steps: int = 3_000  # deterministic evaluation budget, in budget_unit
    replay_size: int = 1_000_000
    checkpoint_every: int = 25  # epoch_NNNNN.pt (no replay) every this many epochs; latest.pt every epoch
    torch_threads: int = 0  # the learner's torch threads (0: auto, min(2, CPUs)), set by the trainer
    device: str = "auto"  # "auto" (cuda if available), "cpu" or "cuda"
    save_replay: bool = True  # include the replay buffer in checkpoints (needed for exact resume)
    # Explore in a pinned collector process during the updates (pipelined_collector.py).
    pipelined_collection: bool = False
    # Stop early once `stop_evals` consecutive evaluations reach this success rate (0: never).
    stop_success: float = 0.0
    stop_evals: int = 2

    def __post_init__(self) -> None:
        _check_choice("budget_unit", self.budget_unit, BUDGET_UNITS)
        _check_choice("device", self.device, DEVICES)
        for name in ("epochs", "eval_every", "replay_size", "checkpoint_every"):
            if getattr(self, name) < 1:
                raise UserError(f"{name} must be a positive integer, got {getattr(self, name)}")
        if self.torch_threads < 0:
            raise UserError(f"torch_threads must be 0 (auto) or a positive count, got {self.torch_threads}")
        if not 0.0 <= self.stop_success <= 1.0:
            raise UserError(
                f"stop_success must be a success rate in [0, 1] (0: off), got {self.stop_success}"
            )
        if self.stop_evals < 1:
            raise UserError(f"stop_evals must be a positive integer, got {self.stop_evals}")
        for name in ("warmup_steps", "expl_steps_per_epoch", "updates_per_epoch", "eval_steps"):
            if getattr(self, name) < 0:
                raise UserError(f"{name} must be >= 0, got {getattr(self, name)}")


def _maple() -> TrainConfig:
    # The original code (docs/original_code.md#hybrid-sac, #entropy-targets-and-their-schedule and
    # #collection-epochs-and-evaluation): SACConfig's defaults are MAPLE's, apart from the task-entropy
    # scale, which the original sets per task (Peg 0.375).
    return TrainConfig(preset="maple", sac=SACConfig(task_entropy_final=None))


def _thesis() -> TrainConfig:
    # Thesis Tables 6.2/6.3 read literally (docs/presets.md): primitives count, gamma 0.95, affordance
    # scale 3 (eq. 4.1).
    # The entropy schedule is MAPLE's, which the thesis says it retained (parameter target 0 at first).
    return TrainConfig(
        preset="thesis",
        env=EnvConfig(
            horizon=150, horizon_unit="primitives", affordance_penalty=3.0, affordance_formula="thesis"
        ),
        sac=SACConfig(gamma=0.95),
        budget_unit="primitives",
        warmup_steps=30_000,
        expl_steps_per_epoch=3_000,
        eval_steps=3_000,
    )


def _thesis_prior() -> TrainConfig:
    # Table 6.3's extension column: shorter first phase and episodes, no affordance, alpha_o 4, and the
    # initial high-entropy phase skipped (thesis section 6.4; docs/presets.md).
    cfg = _thesis()
    cfg.preset = "thesis_prior"
    cfg.env.horizon = 100
    cfg.env.affordance_penalty = 0.0
    cfg.sac.entropy_switch_epoch = -1
    cfg.prior.alpha_o = 4.0
    cfg.warmup_steps = 20_000
    return cfg


def _smoke() -> TrainConfig:
    # Tiny budgets so a Lift run of a few epochs takes seconds (tests, CI); not meant to learn Lift.
    return TrainConfig(
        preset="smoke",
        env=EnvConfig(horizon=40),
        sac=SACConfig(hidden_size=32, batch_size=64, lr=3e-4),
        epochs=2,
        warmup_steps=80,
        expl_steps_per_epoch=80,
        updates_per_epoch=10,
        eval_every=1,
        eval_steps=40,
        replay_size=10_000,
        checkpoint_every=1,
    )


PRESETS = {"maple": _maple, "thesis": _thesis, "thesis_prior": _thesis_prior, "smoke": _smoke}


def load_preset(name: str) -> TrainConfig:
    """A fresh TrainConfig for the named preset (see docs/presets.md)."""
    try:
        return PRESETS[name]()
    except KeyError:
        raise UserError(f"unknown preset {name!r}; valid presets: {', '.join(PRESETS)}") from None


def config_fields(cfg: Any = None, prefix: str = "") -> list[str]:
    """Every overridable dotted field name of a TrainConfig (e.g. "sac.gamma", "env.task", "seed")."""
    cfg = TrainConfig() if cfg is None else cfg
    names: list[str] = []
    for f in dataclasses.fields(cfg):
        value = getattr(cfg, f.name)
        if dataclasses.is_dataclass(value):
            names.extend(config_fields(value, f"{prefix}{f.name}."))
        else:
            names.append(prefix + f.name)
    return names


def apply_overrides(cfg: TrainConfig, overrides: dict[str, Any]) -> TrainConfig:
    """A copy of `cfg` with dotted fields set, string values parsed to the field's type."""
    for key, value in overrides.items():
        key = RENAMED_FIELDS.get(key, key)
        cfg = _set_field(cfg, key.split("."), value, key)
    return cfg


def _set_field(obj: Any, path: list[str], value: Any, key: str) -> Any:
    hints = typing.get_type_hints(type(obj))
    names = [f.name for f in dataclasses.fields(obj)]
    head = path[0]
    if head not in names or (len(path) > 1) != dataclasses.is_dataclass(getattr(obj, head)):
        raise UserError(_unknown_field(key))
    if len(path) > 1:
        new = _set_field(getattr(obj, head), path[1:], value, key)
    else:
        new = parse_value(hints[head], value, key)
    return dataclasses.replace(obj, **{head: new})  # replace re-runs __post_init__ validation


def parse_value(hint: Any, value: Any, key: str) -> Any:
    """`value` (a string from the command line, or already typed) converted to the type `hint`."""
    if isinstance(hint, types.UnionType) or typing.get_origin(hint) is typing.Union:
        options = typing.get_args(hint)
        if type(None) in options and (value is None or str(value).strip().lower() in ("none", "null", "")):
            return None
        (hint,) = [option for option in options if option is not type(None)]
    if typing.get_origin(hint) is tuple:
        items = value if isinstance(value, list | tuple) else [v for v in str(value).split(",") if v.strip()]
        return tuple(str(item).strip() for item in items)
    if hint is bool:
        text = str(value).strip().lower()
        if text in ("1", "true", "yes", "on"):
            return True
        if text in ("0", "false", "no", "off"):
            return False
        raise UserError(f"{key} must be true or false, got {value!r}")
    try:
        if hint is int and not isinstance(value, int):
            number = float(value)  # accepts "1e6"; "1.5" is still an error
            if not number.is_integer():
                raise ValueError
            return int(number)
        return hint(value)
    except (TypeError, ValueError):
        raise UserError(f"{key} must be {hint.__name__}, got {value!r}") from None


def config_from_dict(data: dict[str, Any]) -> TrainConfig:
    """Rebuild a TrainConfig from its `asdict` (config.json), older versions' fields upgraded
    (`upgraded_config_dict`); unknown keys are an error."""
    if not isinstance(data, dict):
        raise UserError(f"a config is a mapping of field names to values, not {type(data).__name__}")
    data = upgraded_config_dict({key: value for key, value in data.items() if key not in RUN_INFO_KEYS})
    return _from_dict(TrainConfig, data)


def upgraded_config_dict(data: dict[str, Any]) -> dict[str, Any]:
    """A copy of a config.json mapping with older versions' fields renamed (RENAMED_FIELDS), retired
    ones (RETIRED_FIELDS) dropped and added ones (ADDED_FIELDS) filled in."""
    data = copy.deepcopy(data)
    for old, new in RENAMED_FIELDS.items():
        section, leaf = _field_section(data, old)
        if section is not None and leaf in section:
            target, new_leaf = _field_section(data, new)
            target.setdefault(new_leaf, section.pop(leaf))
    for name in RETIRED_FIELDS:
        section, leaf = _field_section(data, name)
        if section is not None:
            section.pop(leaf, None)
    for name, value in ADDED_FIELDS.items():
        section, leaf = _field_section(data, name)
        if section is not None:
            section.setdefault(leaf, value)
    return data


def _field_section(data: dict[str, Any], name: str) -> tuple[dict[str, Any] | None, str]:
    """(the mapping of a nested config dict that holds dotted field `name`, or None; the field's key)."""
    *parents, leaf = name.split(".")
    section: Any = data
    for parent in parents:
        section = section.get(parent) if isinstance(section, dict) else None
    return (section if isinstance(section, dict) else None), leaf


def config_from_file(path: str | Path) -> TrainConfig:
    """The TrainConfig a run directory's config.json holds; what is wrong with the file names it."""
    path = Path(path)
    if not path.is_file():
        raise UserError(f"{path} does not exist: {path.parent} is not a maple-rl run directory")
    try:
        data = json.loads(path.read_text())
    except (UnicodeDecodeError, json.JSONDecodeError) as err:
        raise UserError(f"{path} is not valid JSON: {err}") from None
    try:
        return config_from_dict(data)
    except UserError as err:
        raise UserError(f"{path}: {err}") from None


def _from_dict(cls: type, data: Any, prefix: str = "") -> Any:
    if not isinstance(data, dict):
        raise UserError(f"{prefix.rstrip('.')} must be a mapping of its fields, got {data!r}")
    hints = typing.get_type_hints(cls)
    valid = {f.name for f in dataclasses.fields(cls)}
    unknown = sorted(set(data) - valid)
    if unknown:
        raise UserError(_unknown_field(prefix + unknown[0]))
    kwargs = {
        name: _from_dict(hints[name], value, f"{prefix}{name}.")
        if dataclasses.is_dataclass(hints[name])
        else parse_value(hints[name], value, prefix + name)
        for name, value in data.items()
    }
    return cls(**kwargs)


def _unknown_field(key: str) -> str:
    return f"unknown config field {key!r}; valid fields: {', '.join(config_fields())}"
