"""The documentation that is generated from the code is up to date."""

from pathlib import Path

from hyst_experiments.param_docs import markdown

ROOT = Path(__file__).resolve().parents[1]


def test_parameter_reference_matches_the_code():
    assert (ROOT / "docs" / "PARAMETERS.md").read_text() == markdown(), \
        "regenerate it: hyst_params > docs/PARAMETERS.md"
