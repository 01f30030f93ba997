"""Campaign files: validation before anything runs, Monte Carlo draws, case hashes (no Dask)."""

from __future__ import annotations

import numpy as np
import pytest
from campaign_cases import BASE

from twin.campaign import CampaignError, load_campaign, run_campaign
from twin.campaign.spec import Distribution, scenario_keys
from twin.cli import main
from twin.config import load_scenario
from twin.core.errors import ScenarioError


def test_base_campaign_cases(write_campaign):
    camp = load_campaign(write_campaign(BASE))
    assert len(camp.cases) == 24  # 2 grid points x 12 draws
    assert camp.swept == [
        "hydraulics.oil.bulk_modulus_pa",
        "hydraulics.valve.spool_natural_frequency_hz",
    ]
    assert camp.units["hydraulics.oil.bulk_modulus_pa"] == "Pa"
    assert [c.index for c in camp.cases] == list(range(24))
    # the draws are crossed with every grid point: the same 12 at each bulk modulus
    f = [c.params["hydraulics.valve.spool_natural_frequency_hz"] for c in camp.cases]
    assert f[:12] == f[12:]
    assert len(set(f[:12])) == 12
    assert all(350.0 <= x <= 650.0 for x in f)
    assert {c.params["hydraulics.oil.bulk_modulus_pa"] for c in camp.cases} == {1.2e9, 1.6e9}
    assert all(c.overrides["run.duration_s"] == 0.05 for c in camp.cases)
    assert len({c.param_hash for c in camp.cases}) == 24
    assert all(not c.error for c in camp.cases)


def test_same_seed_same_cases_other_seed_other_draws(write_campaign):
    a = load_campaign(write_campaign(BASE, "a.toml"))
    b = load_campaign(write_campaign(BASE, "b.toml"))
    c = load_campaign(write_campaign(BASE.replace("seed = 7", "seed = 8"), "c.toml"))
    assert [x.params for x in a.cases] == [x.params for x in b.cases]
    assert [x.param_hash for x in a.cases] == [x.param_hash for x in b.cases]
    key = "hydraulics.valve.spool_natural_frequency_hz"
    fa = [x.params[key] for x in a.cases]
    fc = [x.params[key] for x in c.cases]
    assert all(u != v for u, v in zip(fa, fc, strict=True))


def test_adding_a_key_keeps_the_other_keys_draws(write_campaign):
    extra = """
    [montecarlo."hydraulics.cylinder.seal_coulomb_force_n"]
    distribution = "uniform"
    low = 100.0
    high = 300.0
    """
    a = load_campaign(write_campaign(BASE, "a.toml"))
    b = load_campaign(write_campaign(BASE + extra, "b.toml"))
    key = "hydraulics.valve.spool_natural_frequency_hz"
    assert [x.params[key] for x in a.cases] == [x.params[key] for x in b.cases]
    seal = [x.params["hydraulics.cylinder.seal_coulomb_force_n"] for x in b.cases]
    assert all(100.0 <= s <= 300.0 for s in seal)


# sample statistics of 20000 draws: 4 standard errors of the estimate (a false failure about
# once in 16000 seeds; the seed is fixed, so this either always passes or always fails)
N_DRAWS = 20000


@pytest.mark.parametrize(
    ("dist", "check"),
    [
        (
            Distribution("k", "uniform", "Pa", low=2.0, high=6.0),
            lambda x: abs(x.mean() - 4.0) < 4 * (4 / 12**0.5) / N_DRAWS**0.5,
        ),
        (
            Distribution("k", "normal", "Pa", mean=10.0, std=2.0),
            lambda x: (
                abs(x.mean() - 10.0) < 4 * 2.0 / N_DRAWS**0.5
                and abs(x.std() - 2.0) < 4 * 2.0 / (2 * N_DRAWS) ** 0.5
            ),
        ),
        (
            Distribution("k", "lognormal", "Pa", median=3.0, sigma=0.5),
            lambda x: abs(np.log(x).mean() - np.log(3.0)) < 4 * 0.5 / N_DRAWS**0.5,
        ),
        (
            Distribution("k", "loguniform", "Pa", low=1.0, high=100.0),
            lambda x: abs(np.log10(x).mean() - 1.0) < 4 * (2 / 12**0.5) / N_DRAWS**0.5,
        ),
        # truncated normal: half the mass on each side of the mean stays symmetric
        (
            Distribution("k", "normal", "Pa", mean=0.0, std=1.0, low=-1.0, high=1.0),
            lambda x: x.min() >= -1.0 and x.max() <= 1.0 and abs(np.median(x)) < 0.03,
        ),
        (
            Distribution("k", "lognormal", "Pa", median=1.0, sigma=1.0, low=0.5, high=2.0),
            lambda x: x.min() >= 0.5 and x.max() <= 2.0 and abs(np.median(x) - 1.0) < 0.03,
        ),
    ],
    ids=["uniform", "normal", "lognormal", "loguniform", "normal-truncated", "lognormal-truncated"],
)
def test_distribution_statistics(dist, check):
    x = dist.sample(3, N_DRAWS)
    assert check(x)
    assert np.array_equal(x, dist.sample(3, N_DRAWS))  # same seed, same draws


@pytest.mark.parametrize(
    ("patch", "match"),
    [
        # unknown keys of the campaign file itself
        (("[grid]", "[gird]\n[grid]"), r"unknown key 'gird'; known top-level tables"),
        (("seed = 7", "seed = 7\nworkers = 2"), r"unknown key campaign\.workers"),
        (
            ('distribution = "normal"', 'distribution = "normal"\nmode = 3.0'),
            r"unknown key .*\.mode for a normal distribution",
        ),
        # bad distributions, with the value and the key's unit
        (
            ('distribution = "normal"', 'distribution = "gaussian"'),
            r"distribution = 'gaussian': must be one of \['lognormal', 'loguniform', 'normal', ",
        ),
        (("std = 50.0", "std = -5.0"), r"\.std = -5\.0 Hz: must be > 0"),
        (("low = 350.0", "low = 700.0"), r"\.low = 700\.0 Hz: must be below high = 650\.0 Hz"),
        (("mean = 500.0", "mean = 1000.0"), r"the bounds \[350, 650\] Hz hold almost none"),
        (("mean = 500.0\n", ""), r"a normal distribution needs mean and std"),
        (("std = 50.0", 'std = "wide"'), r"\.std = 'wide' Hz: must be a finite number"),
        # scenario keys are checked against the base scenario, with a suggestion
        (
            ('"hydraulics.oil.bulk_modulus_pa" =', '"hydraulics.oil.bulk_modulus" ='),
            r"\[grid\]: unknown scenario key 'hydraulics\.oil\.bulk_modulus' of 'ema-locked-step'"
            r"; did you mean hydraulics\.oil\.bulk_modulus_pa",
        ),
        (('"run.duration_s" =', '"run.duration" ='), r"\[set\]: unknown scenario key"),
        (
            (
                '[montecarlo."hydraulics.valve.spool_natural_frequency_hz"]',
                '[montecarlo."hydraulics.valve"]',
            ),
            r"'hydraulics\.valve' is a table",
        ),
        (("= [1.2e9, 1.6e9]", "= []"), r"must be a non-empty list of values"),
        (
            ('"run.duration_s" = 0.05', '"run.duration_s" = -1.0'),
            r"\[set\]: run\.duration_s = -1\.0 s: must be > 0",
        ),
        (
            ('scenario = "ema-locked-step"', 'scenario = "no-such-scenario"'),
            r"campaign\.scenario = 'no-such-scenario': unknown scenario",
        ),
        (("samples = 12", "samples = 0"), r"campaign\.samples = 0: must be an integer >= 1"),
        (("seed = 7", "seed = -1"), r"campaign\.seed = -1: must be an integer in \[0, 2\*\*63\)"),
        (
            ('"metrics.steps.0.overshoot_pct"]', '"metrics.rms_force_error_n"]'),
            r"a metric is listed twice",
        ),
        (('"metrics.steps.0.overshoot_pct"]', '"status"]'), r"'status' is a column of the"),
        (('name = "t"', 'name = "a/b"'), r"campaign\.name = 'a/b': letters, digits"),
        (("[campaign]", "link = 3\n[campaign]"), r"campaign\.toml: link must be a table"),
    ],
    ids=[
        "top-key",
        "campaign-key",
        "dist-key",
        "dist-name",
        "std",
        "bounds",
        "empty-bounds",
        "missing-mean",
        "not-number",
        "unknown-key",
        "unknown-set-key",
        "table-key",
        "empty-grid",
        "bad-set-value",
        "scenario",
        "samples",
        "seed",
        "metric-twice",
        "metric-column",
        "name",
        "not-a-table",
    ],
)
def test_bad_campaign_file(write_campaign, patch, match):
    old, new = patch
    assert old in BASE
    with pytest.raises(CampaignError, match=match) as e:
        load_campaign(write_campaign(BASE.replace(old, new, 1)))
    assert "\n" not in str(e.value)


def test_link_must_name_a_swept_key(write_campaign):
    text = BASE + '\n[link]\n"hydraulics.cylinder.extra_volume_b_m3" = "run.duration_s"\n'
    with pytest.raises(CampaignError, match=r"\[link\] .* must name a key of \[grid\] or"):
        load_campaign(write_campaign(text))


def test_cli_bad_campaign_exits_2_before_any_case(write_campaign, tmp_path, capsys):
    bad = write_campaign(
        BASE.replace('"hydraulics.oil.bulk_modulus_pa" =', '"hydraulics.oil.bulkmodulus_pa" =')
    )
    out = tmp_path / "out"
    assert main(["campaign", "run", str(bad), "--out", str(out), "--workers", "1"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("error: [grid]: unknown scenario key")
    assert not out.exists()


def test_bad_scheduler_address_before_any_case(write_campaign, tmp_path):
    camp = load_campaign(write_campaign(BASE))
    out = tmp_path / "out"
    with pytest.raises(CampaignError, match=r"--scheduler 'nonsense': not an address like tls"):
        run_campaign(camp, out, scheduler="nonsense")
    with pytest.raises(CampaignError, match=r"--workers sets the local cluster"):
        run_campaign(camp, out, scheduler="tcp://127.0.0.1:8786", workers=2)
    assert not out.exists()


def test_value_the_scenario_rejects_fails_that_case_only(write_campaign):
    # bulk modulus must be > 1e7 Pa: the first grid point's cases are failed cases (recorded
    # as such when the campaign runs), the others are fine
    camp = load_campaign(write_campaign(BASE.replace("[1.2e9, 1.6e9]", "[-1.0, 1.6e9]")))
    bad = [c for c in camp.cases if c.error]
    assert [c.index for c in bad] == list(range(12))
    assert "hydraulics.oil.bulk_modulus_pa = -1.0 Pa: must be > 1e+07" in bad[0].error
    assert all(not c.error for c in camp.cases[12:])


def test_hash_follows_the_case_parameters(write_campaign):
    a = load_campaign(write_campaign(BASE, "a.toml"))
    # a changed grid value: new hashes for those cases only
    b = load_campaign(write_campaign(BASE.replace("1.6e9]", "1.5e9]"), "b.toml"))
    same = [x.param_hash == y.param_hash for x, y in zip(a.cases, b.cases, strict=True)]
    assert same == [True] * 12 + [False] * 12
    # a changed fixed override changes every case
    c = load_campaign(write_campaign(BASE.replace("= 0.05", "= 0.06"), "c.toml"))
    assert not {x.param_hash for x in a.cases} & {x.param_hash for x in c.cases}
    # the same values written as nested tables are the same cases
    nested = BASE.replace('[set]\n"run.duration_s" = 0.05', "[set.run]\nduration_s = 0.05")
    assert nested != BASE
    d = load_campaign(write_campaign(nested, "d.toml"))
    assert [x.param_hash for x in a.cases] == [x.param_hash for x in d.cases]


def test_every_scenario_key_is_settable():
    # the keys a campaign accepts are the scenario's own: each loads with its current value, or
    # is refused on one line that names it (a key that the scenario's settings leave idle)
    sc = load_scenario("mission-roll-pitch")
    keys = scenario_keys(sc)
    for key in (
        "flight.altitude_m",
        "flight.mach",
        "hydraulics.oil.bulk_modulus_pa",
        "dut.ema.rotor_inertia_kg_m2",
        "surfaces.aileron.area_m2",
        "run.seed",
    ):
        assert key in keys, key
    rng = np.random.default_rng(0)
    loaded = 0
    for key in rng.choice(sorted(keys), size=25, replace=False):
        value, _ = keys[key]
        try:
            load_scenario(
                "mission-roll-pitch", {key: list(value) if isinstance(value, tuple) else value}
            )
            loaded += 1
        except ScenarioError as e:
            assert str(e).startswith(f"{key} = "), str(e)
            assert "\n" not in str(e)
    assert loaded >= 15
    assert keys["flight.mach"][1] == "1" and keys["flight.altitude_m"][1] == "m"
