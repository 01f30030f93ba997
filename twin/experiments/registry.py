"""The one table from a scenario's ``kind`` to the experiment that runs it."""

from __future__ import annotations

from twin.config.scenario import Scenario
from twin.core.errors import ScenarioError
from twin.engine.experiment import Experiment
from twin.experiments.mission import MissionExperiment
from twin.experiments.station import (
    DUTSineExperiment,
    DUTStepExperiment,
    LockedStepExperiment,
    OpenLoopExperiment,
)
from twin.experiments.stick import StickExperiment

__all__ = ["EXPERIMENTS", "create_experiment"]

#: kind -> experiment class (the kinds themselves, with what they read, are
#: :data:`twin.config.parts.KINDS`)
EXPERIMENTS: dict[str, type[Experiment]] = {
    "locked_step": LockedStepExperiment,
    "open_loop": OpenLoopExperiment,
    "dut_step": DUTStepExperiment,
    "dut_sine": DUTSineExperiment,
    "mission": MissionExperiment,
    "stick": StickExperiment,
}


def create_experiment(scenario: Scenario) -> Experiment:
    """The experiment of a scenario's kind, built (model, packed state) and ready to run."""
    try:
        cls = EXPERIMENTS[scenario.kind]
    except KeyError:
        raise ScenarioError(f"kind = {scenario.kind!r}: no experiment runs it") from None
    return cls(scenario)
