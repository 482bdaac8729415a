"""The `--params` file (formats/params.md): JSON or TOML, pipeline parameters at the top level
and the model's in a `model` table; every key a field of `Params` or `ModelParams`."""

from __future__ import annotations

import json
import math
import tomllib
from dataclasses import dataclass, fields
from pathlib import Path

from hpe_cli.core.errors import HpeError
from hpe_cli.model.params import ModelParams
from hpe_cli.pipeline.params import Params

_RANGES_BY_UNIT = {  # unit → (lowest, highest) valid value; the widest any parameter needs
    "count": (1, 10_000),
    "m": (0.0, 1.0),  # lengths on or around a hand (depths: _DEPTH_RANGE_M)
    "m/s": (0.0, 100.0),
    "m²": (0.0, 1.0),
    "rad": (0.0, math.pi),
    "°": (0.0, 360.0),
    "°/s": (0.0, 36_000.0),
    "s": (0.0, 3600.0),
    "Hz": (0.0, 1000.0),
    "—": (0.0, 1000.0),  # ratios, weights, gains
}
_DEPTH_RANGE_M = (0.0, 10.0)  # a name with "depth": up to the range of any depth sensor
_RANGES_BY_NAME = {
    # the closing's disc: wider than a finger gap it would merge the hand with what is near it,
    # and a disc of metres is an image of millions of pixels per frame
    "closing_radius_m": (0.0, 0.05),
    "icp_min_fitness": (0.0, 1.0),
    "lock_recheck_frames": (0, 10_000),  # 0: the lock is never checked
}


def valid_range(name: str, unit: str) -> tuple[float, float]:
    """The valid values (lowest, highest) of parameter `name` of unit `unit` (describe_params):
    percentiles 0–100, gains and fitness 0–1, depths 0–10 m, the unit's range otherwise."""
    if name in _RANGES_BY_NAME:
        return _RANGES_BY_NAME[name]
    if name.endswith("_percentile"):
        return (0.0, 100.0)
    if name.endswith("_gain"):
        return (0.0, 1.0)
    if unit == "m" and "depth" in name:
        return _DEPTH_RANGE_M
    return _RANGES_BY_UNIT.get(unit, (0.0, 1000.0))


def _coerce(cls, data: dict, p: Path, where: str = ""):
    """An instance of dataclass `cls` from {name: value}; one-line HpeError naming `p`: each
    value of its type, finite, within its `valid_range`, and a `min_X` no larger than its
    `max_X`."""
    known = {f.name: f.type for f in fields(cls)}
    out = {}
    for k, v in data.items():
        if k not in known:
            raise HpeError(f"{p}: unknown {where}parameter {k!r}")
        t = known[k]
        if t in ("bool", bool):
            if not isinstance(v, bool):
                raise HpeError(f"{p}: {where}parameter {k!r} must be true or false, got {v!r}")
            out[k] = v
            continue
        want = int if t in ("int", int) else float
        if isinstance(v, bool) or not isinstance(v, (int, float)):
            raise HpeError(f"{p}: {where}parameter {k!r} must be {want.__name__}, got {v!r}")
        if not math.isfinite(v):
            raise HpeError(f"{p}: {where}parameter {k!r} must be a finite number, got {v!r}")
        if want is int and v != int(v):
            raise HpeError(f"{p}: {where}parameter {k!r} must be int, got {v!r}")
        unit = _unit(k, want)
        lo, hi = valid_range(k, unit)
        if not lo <= v <= hi:
            shown = "" if unit in ("—", "count") else f" {unit}"
            raise HpeError(
                f"{p}: {where}parameter {k!r} must be within {lo:g}–{hi:g}{shown}, got {v!r}"
            )
        out[k] = want(v)
    obj = cls(**out)
    for f in fields(cls):
        if f.name.startswith("min_") and hasattr(obj, "max_" + f.name[4:]):
            lo, hi = getattr(obj, f.name), getattr(obj, "max_" + f.name[4:])
            if lo > hi:
                raise HpeError(
                    f"{p}: {where}parameter {f.name!r} ({lo!r}) must not exceed "
                    f"{'max_' + f.name[4:]!r} ({hi!r})"
                )
    return obj


def _read_table(p: Path) -> dict:
    try:
        text = p.read_text(encoding="utf-8")
    except OSError as e:
        raise HpeError(f"{p}: cannot read parameters ({e.strerror})") from None
    except UnicodeDecodeError:
        raise HpeError(f"{p}: not UTF-8 text (parameters are JSON or TOML)") from None
    try:
        data = tomllib.loads(text) if p.suffix.lower() == ".toml" else json.loads(text)
    except (tomllib.TOMLDecodeError, json.JSONDecodeError) as e:
        raise HpeError(f"{p}: not valid {p.suffix.lstrip('.').upper() or 'JSON'} ({e})") from None
    if not isinstance(data, dict):
        raise HpeError(f"{p}: expected a table of parameter names and values")
    return data


def load_params(path: str | Path | None) -> Params:
    """Defaults overridden by a JSON or TOML file of {name: value}; errors name the file.
    A `model` table in the file is for the model stages (see `load_all_params`)."""
    return load_all_params(path)[0]


def load_all_params(path: str | Path | None):
    """(Params, ModelParams) from one JSON/TOML file: pipeline parameters at the top level,
    the model's (hpe_cli/model/params.py) in a `model` table."""
    if path is None:
        return Params(), ModelParams()
    p = Path(path)
    data = dict(_read_table(p))
    model = data.pop("model", {})
    if not isinstance(model, dict):
        raise HpeError(f"{p}: `model` must be a table of model parameters")
    return _coerce(Params, data, p), _coerce(ModelParams, model, p, "model ")


@dataclass(frozen=True)
class ParamDoc:
    """One key of the `--params` file: its table (`""` or `model`), name, default, unit and
    meaning (the comment beside the field in its dataclass)."""

    table: str
    name: str
    default: object
    unit: str
    meaning: str


_UNITS = (  # name suffix → unit
    ("_m_s", "m/s"),
    ("_deg_s", "°/s"),
    ("_m2", "m²"),
    ("_m", "m"),
    ("_deg", "°"),
    ("_rad", "rad"),
    ("_hz", "Hz"),
    ("_s", "s"),
)


def _unit(name: str, kind: type) -> str:
    if kind is bool:
        return "true/false"
    if kind is int:
        return "count"
    return next((u for suffix, u in _UNITS if name.endswith(suffix)), "—")


def _field_comments(cls: type) -> dict[str, str]:
    """The trailing comment of each field of dataclass `cls`, read from its source."""
    import inspect
    import io
    import tokenize

    lines, _ = inspect.getsourcelines(cls)
    out: dict[str, str] = {}
    name = None
    for tok in tokenize.generate_tokens(io.StringIO("".join(lines)).readline):
        if tok.type == tokenize.NAME and tok.start[1] == 4 and name is None:
            name = tok.string
        elif tok.type == tokenize.COMMENT and name is not None and tok.start[1] > 4:
            out.setdefault(name, tok.string.lstrip("# ").strip())
        elif tok.type == tokenize.NEWLINE:
            name = None
    return out


def describe_params() -> list[ParamDoc]:
    """Every key of the `--params` file with its default, unit and meaning."""
    rows: list[ParamDoc] = []
    for table, cls in (("", Params), ("model", ModelParams)):
        comments = _field_comments(cls)
        for f in fields(cls):
            kind = {"bool": bool, "int": int, "float": float}.get(str(f.type), f.type)
            rows.append(
                ParamDoc(table, f.name, f.default, _unit(f.name, kind), comments.get(f.name, ""))
            )
    return rows


def params_table(table: str) -> str:
    """The Markdown table of one table of the `--params` file (formats/params.md)."""
    lines = ["| key | default | unit | valid | meaning |", "|---|---|---|---|---|"]
    for d in describe_params():
        if d.table == table:
            default = str(d.default).lower() if isinstance(d.default, bool) else f"{d.default!r}"
            lo, hi = valid_range(d.name, d.unit)
            valid = "" if d.unit == "true/false" else f"{lo:g}–{hi:g}"
            lines.append(f"| `{d.name}` | {default} | {d.unit} | {valid} | {d.meaning} |")
    return "\n".join(lines) + "\n"


PAGE = "formats/params.md"
_TABLE_START = "<!-- table {} -->"
_TABLE_END = "<!-- end -->"


def render_page(page: str) -> str:
    """`page` (the text of formats/params.md) with its generated tables brought up to date: the
    lines between `<!-- table pipeline -->` / `<!-- table model -->` and `<!-- end -->`."""
    for label, table in (("pipeline", ""), ("model", "model")):
        start = _TABLE_START.format(label)
        a = page.index(start) + len(start)
        b = page.index(_TABLE_END, a)
        page = page[:a] + "\n" + params_table(table) + page[b:]
    return page


if __name__ == "__main__":  # python -m hpe_cli.io.params_file: regenerate formats/params.md
    import sys

    path = Path(sys.argv[1] if len(sys.argv) > 1 else PAGE)
    path.write_text(render_page(path.read_text(encoding="utf-8")), encoding="utf-8")
