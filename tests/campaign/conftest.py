"""Fixtures of the campaign tests."""

from __future__ import annotations

import textwrap
from pathlib import Path

import pytest


@pytest.fixture
def write_campaign(tmp_path):
    """Write campaign TOML text to a file and return its path."""

    def write(text: str, name: str = "campaign.toml") -> Path:
        p = tmp_path / name
        p.write_text(textwrap.dedent(text))
        return p

    return write
