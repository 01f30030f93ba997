"""Campaign files: a base scenario, a grid and Monte Carlo draws over scenario keys, metrics.

A campaign file is TOML::

    [campaign]
    name = "ema-tolerances"
    scenario = "ema-dut-step"          # scenario name, or a .toml path relative to this file
    seed = 1                           # seed of the Monte Carlo draws
    samples = 40                       # Monte Carlo draws (crossed with every grid point)
    sampling = "random"                # random | latin-hypercube | sobol (scipy.stats.qmc)
    metrics = ["metrics.force_error_rms_n", "metrics.steps.0.rise_time_s"]

    [set]                              # fixed overrides of every case
    "run.duration_s" = 0.1

    [grid]                             # full factorial over these values
    "hydraulics.oil.bulk_modulus_pa" = [1.2e9, 1.6e9]

    [montecarlo."hydraulics.valve.spool_natural_frequency_hz"]
    distribution = "normal"            # uniform | loguniform | normal | lognormal
    mean = 500.0
    std = 25.0
    low = 400.0                        # optional truncation of normal and lognormal
    high = 600.0
    source = "assumed: valve bandwidth tolerance"

    [link]                             # a key taking another key's value in every case
    "hydraulics.cylinder.extra_volume_b_m3" = "hydraulics.cylinder.extra_volume_a_m3"

``sampling``: ``random`` draws each key from its own stream (seed and key); ``latin-hypercube``
and ``sobol`` (scrambled, ``samples`` a power of 2) place the points of all Monte Carlo keys
together, space-filling (:mod:`scipy.stats.qmc`, seeded by ``seed``), each key's coordinate
then mapped through its distribution's inverse CDF; adding a key changes the design.

Keys are dotted scenario keys exactly as ``twin run --set KEY=VALUE`` takes them. Every key is
checked against the base scenario before a case runs; a value that the scenario rejects (a draw
out of a parameter's range) makes that one case fail with the scenario's message.
"""

from __future__ import annotations

import difflib
import hashlib
import itertools
import json
import math
import os
import re
import tomllib
import zlib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from scipy import stats
from scipy.special import ndtr

from twin.config import Scenario, load_scenario
from twin.config.keys import scenario_keys as config_keys
from twin.core.errors import ScenarioError, shown
from twin.core.resources import shipped_path

__all__ = [
    "DISTRIBUTIONS",
    "SAMPLINGS",
    "Campaign",
    "CampaignError",
    "Case",
    "Distribution",
    "find_campaign",
    "list_campaigns",
    "load_campaign",
    "scenario_keys",
]


#: Cases a campaign may have (assumed: ~1 s a case on two cores makes 10000 cases about 1.5 h;
#: beyond that a campaign is a batch system's job). Checked before any case is built.
MAX_CASES = 10_000
MAX_FILE_BYTES = 1_000_000  # a campaign file is text of a few kB


class CampaignError(ScenarioError):
    """A campaign file is malformed, names an unknown key or states a bad distribution."""


#: Distribution name -> (required fields, optional fields).
DISTRIBUTIONS: dict[str, tuple[tuple[str, ...], tuple[str, ...]]] = {
    "uniform": (("low", "high"), ()),
    "loguniform": (("low", "high"), ()),
    "normal": (("mean", "std"), ("low", "high")),
    "lognormal": (("median", "sigma"), ("low", "high")),
}
#: ``campaign.sampling``: how the Monte Carlo points fill the unit cube before each key's
#: inverse CDF (``scipy.stats.qmc`` for the space-filling designs).
SAMPLINGS = ("random", "latin-hypercube", "sobol")
_CAMPAIGN_KEYS = {
    "sampling",
    "name",
    "description",
    "scenario",
    "seed",
    "samples",
    "metrics",
    "smaller_is_worse",
}
#: Columns of the campaign table besides the parameters and metrics.
RESERVED_COLUMNS = ("case_id", "index", "status", "error", "wall_time_s")
_TOP_KEYS = {"campaign", "set", "grid", "montecarlo", "link"}


@dataclass(frozen=True)
class Distribution:
    """A Monte Carlo distribution of one scenario key (values in the key's SI unit).

    ``normal``: ``mean``, ``std``; ``lognormal``: ``median`` and ``sigma`` (the standard
    deviation of the value's natural log, dimensionless); ``uniform`` and ``loguniform``:
    ``low``, ``high``. ``normal`` and ``lognormal`` are truncated to ``[low, high]`` when
    those are given (sampled by inverse CDF, so a draw never falls outside).
    """

    key: str
    kind: str
    unit: str
    mean: float = math.nan
    std: float = math.nan
    median: float = math.nan
    sigma: float = math.nan
    low: float = -math.inf
    high: float = math.inf
    source: str = ""

    def frozen(self):
        """The distribution as a frozen :mod:`scipy.stats` distribution (``uniform``,
        ``loguniform``, ``truncnorm``; the lognormal as a truncated normal of the log, mapped
        back by :meth:`ppf`)."""
        if self.kind == "uniform":
            return stats.uniform(loc=self.low, scale=self.high - self.low)
        if self.kind == "loguniform":
            return stats.loguniform(self.low, self.high)
        if self.kind == "normal":
            loc, scale, lo, hi = self.mean, self.std, self.low, self.high
        else:
            loc, scale = math.log(self.median), self.sigma
            lo = math.log(self.low) if self.low > 0 else -math.inf
            hi = math.log(self.high) if math.isfinite(self.high) else math.inf
        return stats.truncnorm((lo - loc) / scale, (hi - loc) / scale, loc=loc, scale=scale)

    def ppf(self, u: np.ndarray) -> np.ndarray:
        """Values at the cumulative probabilities ``u`` in [0, 1) (inverse CDF)."""
        x = self.frozen().ppf(u)
        if self.kind == "lognormal":
            x = np.exp(x)
        # the inverse CDF can round a hair past a bound
        return np.clip(x, self.low, self.high)

    def sample(self, seed: int, n: int) -> np.ndarray:
        """``n`` random draws; the stream depends on the campaign seed and this key only, so
        adding or removing another key leaves this key's draws unchanged."""
        ss = np.random.SeedSequence([seed, zlib.crc32(self.key.encode())])
        return self.ppf(np.random.default_rng(ss).random(n))

    def describe(self) -> str:
        u = f" {self.unit}" if self.unit not in ("", "1") else ""
        if self.kind in ("uniform", "loguniform"):
            txt = f"{self.kind}({self.low:g}..{self.high:g}){u}"
        elif self.kind == "normal":
            txt = f"normal(mean {self.mean:g}, std {self.std:g}){u}"
        else:
            txt = f"lognormal(median {self.median:g}{u}, sigma {self.sigma:g})"
        if self.kind in ("normal", "lognormal") and (
            math.isfinite(self.low) or math.isfinite(self.high)
        ):
            txt += f" truncated to [{self.low:g}, {self.high:g}]{u}"
        return txt


@dataclass(frozen=True)
class Case:
    """One run of a campaign: its index, its overrides and the hash of its parameters."""

    index: int
    params: dict[str, Any]
    overrides: dict[str, Any]
    param_hash: str
    error: str = ""

    @property
    def case_id(self) -> str:
        """Directory name of the case: index and the first hash digits (a changed campaign
        file gives changed cases new directories instead of mixing them with old results)."""
        return f"{self.index:04d}-{self.param_hash[:10]}"


@dataclass(frozen=True)
class Campaign:
    """A validated campaign: base scenario, swept keys, the cases, the metrics."""

    name: str
    description: str
    scenario: str
    scenario_path: Path
    seed: int
    samples: int
    metrics: tuple[str, ...]
    smaller_is_worse: tuple[str, ...]
    fixed: dict[str, Any]
    grid: dict[str, list[Any]]
    montecarlo: dict[str, Distribution]
    links: dict[str, str]
    cases: tuple[Case, ...] = field(repr=False)
    source: str = ""
    text: str = field(default="", repr=False)
    units: dict[str, str] = field(default_factory=dict, repr=False)
    sources: dict[str, str] = field(default_factory=dict, repr=False)
    sampling: str = "random"

    @property
    def swept(self) -> list[str]:
        """The keys that vary between cases (grid, then Monte Carlo), in file order."""
        return [*self.grid, *self.montecarlo]

    @property
    def parameters(self) -> list[str]:
        """Every per-case parameter column: swept keys, then linked keys."""
        return [*self.swept, *self.links]


# ------------------------------------------------------------------ finding campaign files


def campaign_dirs() -> list[Path]:
    """Folders searched for campaigns by name: ``$TWIN_CAMPAIGN_PATH`` (folders separated by
    ``os.pathsep``), then the shipped ones (package data ``twin/campaigns/``)."""
    dirs = [Path(p) for p in os.environ.get("TWIN_CAMPAIGN_PATH", "").split(os.pathsep) if p]
    dirs.append(shipped_path("campaigns"))
    return dirs


def list_campaigns() -> dict[str, Path]:
    """Shipped and user campaign files by name (a user's folder first)."""
    found: dict[str, Path] = {}
    for d in campaign_dirs():
        if d.is_dir():
            for p in sorted(d.glob("*.toml")):
                found.setdefault(p.stem, p)
    return found


def find_campaign(name_or_path: str | Path) -> Path:
    """The file of a campaign name (``ema-force-loop-tolerances``) or ``.toml`` path."""
    text = str(name_or_path)
    if text.endswith(".toml") or os.sep in text or "/" in text:
        if not Path(text).is_file():
            raise CampaignError(f"campaign file {shown(text)} does not exist")
        return Path(text)
    known = list_campaigns()
    if text not in known:
        near = difflib.get_close_matches(text, list(known), n=3, cutoff=0.6)
        hint = f"; did you mean {', '.join(near)}?" if near else f"; known: {', '.join(known)}"
        raise CampaignError(f"unknown campaign {shown(text)}{hint}")
    return known[text]


# ------------------------------------------------------------------ scenario keys


def scenario_keys(sc: Scenario) -> dict[str, tuple[Any, str]]:
    """Every dotted key a campaign can set on a scenario -> (value, SI unit): the keys of
    ``twin run --set`` (:func:`twin.config.keys.scenario_keys`), shared and per station."""
    return {k: (i.value, i.unit) for k, i in config_keys(sc, per_station=True).items()}


# ------------------------------------------------------------------ parsing


def _fmt_value(v: Any, unit: str) -> str:
    return f"{shown(v)}" + (f" {unit}" if unit not in ("", "1") else "")


def _flatten(table: dict[str, Any], prefix: str, stop) -> dict[str, Any]:
    """Nested TOML tables -> dotted keys; ``stop(value)`` says a value is a leaf."""
    out: dict[str, Any] = {}
    for k, v in table.items():
        key = f"{prefix}.{k}" if prefix else k
        if isinstance(v, dict) and not stop(v):
            items = _flatten(v, key, stop)
        else:
            items = {key: v}
        for kk, vv in items.items():
            if kk in out:
                raise CampaignError(f"key {kk!r} is given twice (dotted and as a table)")
            out[kk] = vv
    return out


def _number(where: str, name: str, v: Any, unit: str) -> float:
    if isinstance(v, bool) or not isinstance(v, int | float) or not math.isfinite(v):
        raise CampaignError(f"{where}.{name} = {_fmt_value(v, unit)}: must be a finite number")
    return float(v)


def _distribution(key: str, spec: Any, unit: str, where: str) -> Distribution:
    if not isinstance(spec, dict):
        raise CampaignError(f"{where} = {shown(spec)}: must be a table with a 'distribution'")
    kind = spec.get("distribution")
    if kind not in DISTRIBUTIONS:
        raise CampaignError(
            f"{where}.distribution = {kind!r}: must be one of {sorted(DISTRIBUTIONS)}"
        )
    required, optional = DISTRIBUTIONS[kind]
    allowed = {"distribution", "source", *required, *optional}
    for k in spec:
        if k not in allowed:
            raise CampaignError(
                f"unknown key {where}.{k} for a {kind} distribution; known: {sorted(allowed)}"
            )
    for k in required:
        if k not in spec:
            raise CampaignError(f"{where}: a {kind} distribution needs {' and '.join(required)}")
    vals = {
        k: _number(where, k, spec[k], "1" if k == "sigma" else unit)
        for k in (*required, *optional)
        if k in spec
    }
    source = spec.get("source", "")
    if not isinstance(source, str):
        raise CampaignError(f"{where}.source = {source!r}: must be a string")
    lo, hi = vals.get("low", -math.inf), vals.get("high", math.inf)
    if lo >= hi:
        raise CampaignError(
            f"{where}.low = {_fmt_value(lo, unit)}: must be below high = {_fmt_value(hi, unit)}"
        )
    if kind == "loguniform" and lo <= 0:
        raise CampaignError(f"{where}.low = {_fmt_value(lo, unit)}: loguniform needs low > 0")
    if kind == "normal":
        if vals["std"] <= 0:
            raise CampaignError(f"{where}.std = {_fmt_value(vals['std'], unit)}: must be > 0")
        scale, loc = vals["std"], vals["mean"]
        zlo, zhi = (lo - loc) / scale, (hi - loc) / scale
    if kind == "lognormal":
        if vals["median"] <= 0:
            raise CampaignError(f"{where}.median = {_fmt_value(vals['median'], unit)}: must be > 0")
        if vals["sigma"] <= 0:
            raise CampaignError(f"{where}.sigma = {vals['sigma']!r}: must be > 0")
        if "low" in vals and lo <= 0:
            raise CampaignError(f"{where}.low = {_fmt_value(lo, unit)}: lognormal needs low > 0")
        loc, scale = math.log(vals["median"]), vals["sigma"]
        zlo = (math.log(lo) - loc) / scale if lo > 0 else -math.inf
        zhi = (math.log(hi) - loc) / scale
    if kind in ("normal", "lognormal") and float(ndtr(zhi) - ndtr(zlo)) < 1e-9:
        raise CampaignError(
            f"{where}: the bounds [{lo:g}, {hi:g}]{'' if unit in ('', '1') else ' ' + unit} "
            f"hold almost none of the {kind} distribution (more than 6 standard deviations "
            "from its centre)"
        )
    return Distribution(key=key, kind=kind, unit=unit, source=source, **vals)


def _check_key(key: str, known: dict[str, tuple[Any, str]], where: str, scenario: str) -> str:
    if key in known:
        return known[key][1]
    prefix = key + "."
    if any(k.startswith(prefix) for k in known):
        raise CampaignError(f"{where}: {key!r} is a table of scenario {scenario!r}, not a value")
    near = difflib.get_close_matches(key, list(known), n=3, cutoff=0.6)
    hint = f"; did you mean {', '.join(near)}?" if near else ""
    raise CampaignError(f"{where}: unknown scenario key {key!r} of {scenario!r}{hint}")


def _canonical(obj: Any) -> str:
    return json.dumps(obj, sort_keys=True, separators=(",", ":"), default=repr)


def _jsonable(v: Any) -> Any:
    if isinstance(v, np.generic):
        return v.item()
    if isinstance(v, tuple):
        return [_jsonable(x) for x in v]
    return v


def load_campaign(path: str | Path) -> Campaign:
    """Read and validate a campaign file (a path, or the name of a shipped campaign or of one in
    ``$TWIN_CAMPAIGN_PATH``); every case's scenario is resolved (and hashed) here, before anything
    runs.

    Raises
    ------
    CampaignError
        Unknown key in the campaign file, unknown scenario key, bad distribution, bad metric
        path, or a fixed override that the base scenario rejects.
    """
    path = find_campaign(path)
    try:
        size = path.stat().st_size
        if size > MAX_FILE_BYTES:
            raise CampaignError(f"{path.name}: {size} bytes, a campaign file is at most "
                                f"{MAX_FILE_BYTES}")  # fmt: skip
        text = path.read_text()
        data = tomllib.loads(text)
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as e:
        raise CampaignError(f"{path.name}: not valid TOML: {e}") from None
    except RecursionError:
        raise CampaignError(f"{path.name}: nested too deeply") from None
    except ValueError as e:  # an integer beyond Python's 4300-digit limit
        raise CampaignError(f"{path.name}: not a usable TOML value: {e}") from None
    except OSError as e:
        raise CampaignError(f"{path}: cannot read: {e.strerror or e}") from None
    for k in data:
        if k not in _TOP_KEYS:
            raise CampaignError(
                f"{path.name}: unknown key {k!r}; known top-level tables: {sorted(_TOP_KEYS)}"
            )
    head = data.get("campaign")
    if not isinstance(head, dict):
        raise CampaignError(f"{path.name}: missing the [campaign] table")
    for k in head:
        if k not in _CAMPAIGN_KEYS:
            raise CampaignError(
                f"{path.name}: unknown key campaign.{k}; known: {sorted(_CAMPAIGN_KEYS)}"
            )
    for k in ("name", "scenario", "metrics"):
        if k not in head:
            raise CampaignError(f"{path.name}: missing key campaign.{k}")
    name, desc, scen = head["name"], head.get("description", ""), head["scenario"]
    for k, v in (("name", name), ("description", desc), ("scenario", scen)):
        if not isinstance(v, str) or (k != "description" and not v):
            raise CampaignError(f"campaign.{k} = {shown(v)}: must be a non-empty string")
    if not re.fullmatch(r"[A-Za-z0-9][A-Za-z0-9_.-]{0,99}", name):
        raise CampaignError(
            f"campaign.name = {name!r}: letters, digits, '_', '.' and '-' only (it names the "
            "campaign directory)"
        )
    seed = head.get("seed", 0)
    if isinstance(seed, bool) or not isinstance(seed, int) or not 0 <= seed <= 2**63 - 1:
        raise CampaignError(f"campaign.seed = {shown(seed)}: must be an integer in [0, 2**63)")
    metrics = head["metrics"]
    if (
        not isinstance(metrics, list)
        or not metrics
        or not all(isinstance(m, str) and m for m in metrics)
    ):
        raise CampaignError(f"campaign.metrics = {shown(metrics)}: must be a list of dotted paths")
    clash = [m for m in metrics if m in RESERVED_COLUMNS]
    if clash:
        raise CampaignError(
            f"campaign.metrics: {clash[0]!r} is a column of the campaign table; name a path "
            "into summary.json such as 'metrics.rms_force_error_n'"
        )
    if len(set(metrics)) != len(metrics):
        raise CampaignError(f"campaign.metrics = {shown(metrics)}: a metric is listed twice")
    smaller = head.get("smaller_is_worse", [])
    if not isinstance(smaller, list) or any(m not in metrics for m in smaller):
        raise CampaignError(
            f"campaign.smaller_is_worse = {shown(smaller)}: must list metrics of campaign.metrics"
        )

    scen_path = Path(scen)
    if scen_path.suffix == ".toml" and not scen_path.is_absolute():
        scen_path = path.parent / scen_path
    ref = str(scen_path) if scen_path.suffix == ".toml" else scen
    try:
        base = load_scenario(ref)
    except ScenarioError as e:
        raise CampaignError(f"campaign.scenario = {scen!r}: {e}") from None
    known = scenario_keys(base)

    for tbl in ("set", "grid", "montecarlo", "link"):
        if not isinstance(data.get(tbl, {}), dict):
            raise CampaignError(f"{path.name}: {tbl} must be a table")
    fixed = _flatten(data.get("set", {}), "", lambda v: False)
    grid_raw = _flatten(data.get("grid", {}), "", lambda v: "values" in v)
    mc_raw = _flatten(data.get("montecarlo", {}), "", lambda v: "distribution" in v)
    links = _flatten(data.get("link", {}), "", lambda v: False)

    units: dict[str, str] = {}
    seen: dict[str, str] = {}
    for tbl, keys in (("set", fixed), ("grid", grid_raw), ("montecarlo", mc_raw), ("link", links)):
        for key in keys:
            if key in seen:
                raise CampaignError(f"{key!r} is in both [{seen[key]}] and [{tbl}]")
            seen[key] = tbl
            units[key] = _check_key(key, known, f"[{tbl}]", base.name)
    for m in metrics:
        if m in seen:
            raise CampaignError(f"campaign.metrics: {m!r} is a scenario key of [{seen[m]}]")

    grid: dict[str, list[Any]] = {}
    sources: dict[str, str] = {}
    for key, spec in grid_raw.items():
        where = f"[grid] {key!r}"
        values = spec
        if isinstance(spec, dict):
            sources[key] = spec.get("source", "")
            if not isinstance(sources[key], str):
                raise CampaignError(f"{where}.source = {sources[key]!r}: must be a string")
            extra = set(spec) - {"values", "source"}
            if extra:
                raise CampaignError(
                    f"unknown key {where}.{sorted(extra)[0]}; known: source, values"
                )
            values = spec["values"]
        if not isinstance(values, list) or not values:
            raise CampaignError(f"{where} = {shown(values)}: must be a non-empty list of values")
        grid[key] = [_jsonable(v) for v in values]
    samples = head.get("samples", 1 if not mc_raw else None)
    if mc_raw and samples is None:
        raise CampaignError("campaign.samples: Monte Carlo needs the number of draws")
    if isinstance(samples, bool) or not isinstance(samples, int) or samples < 1:
        raise CampaignError(f"campaign.samples = {shown(samples)}: must be an integer >= 1")
    n_cases = samples * math.prod(len(v) for v in grid.values())
    if n_cases > MAX_CASES:
        factors = [f"{len(v)} {k}" for k, v in grid.items()]
        factors += [f"{samples} samples"] if mc_raw else []
        raise CampaignError(
            f"{path.name}: {n_cases} cases ({' x '.join(factors)}), at most {MAX_CASES}: "
            "split the campaign"
        )
    if samples != 1 and not mc_raw:
        raise CampaignError(f"campaign.samples = {samples!r}: there is no [montecarlo] table")
    mc = {
        key: _distribution(key, spec, units[key], f"[montecarlo.{key!r}]")
        for key, spec in mc_raw.items()
    }
    for dst, src in links.items():
        if not isinstance(src, str) or (src not in grid and src not in mc):
            raise CampaignError(
                f"[link] {dst!r} = {src!r}: must name a key of [grid] or [montecarlo]"
            )
    if not grid and not mc:
        raise CampaignError(f"{path.name}: no [grid] and no [montecarlo]: nothing to sweep")
    try:
        load_scenario(ref, dict(fixed))
    except ScenarioError as e:
        raise CampaignError(f"[set]: {e}") from None

    sampling = head.get("sampling", "random")
    if sampling not in SAMPLINGS:
        raise CampaignError(f"campaign.sampling = {sampling!r}: must be one of {list(SAMPLINGS)}")
    if sampling == "sobol" and samples & (samples - 1):
        raise CampaignError(
            f"campaign.samples = {samples}: Sobol sampling needs a power of 2 (e.g. "
            f"{1 << (samples.bit_length() - 1)} or {1 << samples.bit_length()})"
        )
    if sampling != "random" and not mc:
        raise CampaignError(f"campaign.sampling = {sampling!r}: there is no [montecarlo] table")
    draws = _draws(mc, seed, samples, sampling)
    combos = list(itertools.product(*grid.values())) if grid else [()]
    cases = []
    for gi, combo in enumerate(combos):
        for si in range(samples if mc else 1):
            params: dict[str, Any] = dict(zip(grid, combo, strict=True))
            params.update({key: float(draws[key][si]) for key in mc})
            params.update({dst: params[src] for dst, src in links.items()})
            over = {**fixed, **params}
            idx = gi * (samples if mc else 1) + si
            try:
                sc = load_scenario(ref, dict(over))
                blob = {"scenario": sc.to_dict()}
                err = ""
            except ScenarioError as e:
                blob = {"base": ref, "base_text": _file_sha(base.source), "overrides": over}
                err = str(e)
            h = hashlib.sha256(_canonical(blob).encode()).hexdigest()
            cases.append(Case(index=idx, params=params, overrides=over, param_hash=h, error=err))
    return Campaign(
        name=name,
        description=desc,
        scenario=scen,
        scenario_path=Path(base.source),
        seed=seed,
        samples=samples,
        metrics=tuple(metrics),
        smaller_is_worse=tuple(smaller),
        fixed=fixed,
        grid=grid,
        montecarlo=mc,
        links=links,
        cases=tuple(cases),
        source=str(path),
        text=text,
        units=units,
        sources={**sources, **{k: d.source for k, d in mc.items()}},
        sampling=sampling,
    )


def _draws(mc: dict[str, Distribution], seed: int, n: int, sampling: str
           ) -> dict[str, np.ndarray]:  # fmt: skip
    """``n`` values of every Monte Carlo key by the campaign's sampling."""
    if sampling == "random" or not mc:
        return {key: d.sample(seed, n) for key, d in mc.items()}
    from scipy.stats import qmc

    rng = np.random.default_rng(seed)
    if sampling == "latin-hypercube":
        u = qmc.LatinHypercube(d=len(mc), rng=rng).random(n)
    else:
        u = qmc.Sobol(d=len(mc), scramble=True, rng=rng).random(n)
    return {key: d.ppf(u[:, j]) for j, (key, d) in enumerate(mc.items())}


def _file_sha(path: str) -> str:
    try:
        return hashlib.sha256(Path(path).read_bytes()).hexdigest()
    except OSError:
        return ""
