"""Campaigns: parameter sweeps and Monte Carlo over a scenario, run in parallel with Dask.

A campaign file (TOML, see :mod:`twin.campaign.spec`) names a base scenario, a grid and/or
Monte Carlo distributions over dotted scenario keys, a seed and the metrics to collect from each
case's ``summary.json``. :func:`run_campaign` runs the cases on a local cluster (or an existing
``dask.distributed`` scheduler), each into its own results directory, resumably;
:func:`report_campaign` writes the metrics table, sensitivity plots and the worst cases.

Quick use::

    from twin.campaign import load_campaign, run_campaign, report_campaign
    camp = load_campaign("ema-force-loop-tolerances")  # shipped; or a path
    run = run_campaign(camp, "runs/campaign-ema", workers=2)
    report_campaign("runs/campaign-ema")
"""

from twin.campaign.report import report_campaign
from twin.campaign.runner import CampaignRun, run_campaign, run_case
from twin.campaign.spec import Campaign, CampaignError, Case, Distribution, load_campaign
from twin.campaign.table import build_table, metric_value, read_manifest, read_table

__all__ = [
    "Campaign",
    "CampaignError",
    "CampaignRun",
    "Case",
    "Distribution",
    "build_table",
    "load_campaign",
    "metric_value",
    "read_manifest",
    "read_table",
    "report_campaign",
    "run_campaign",
    "run_case",
]
