"""The LATM's Preisach truths of record, and hybrids of two of them (issue 17).

Two calibrations of the LATM's Preisach core match the JA truth's
characterisation loops (``hyst_calibrate_truth``'s check) and give opposite
verdicts on the NN/JA comparison:

* **A** (:data:`TRUTH_A`): the first calibration, the defaults of
  :class:`~hyst_plant_node.core.latm.LatmPreisachParams` at commit
  :data:`TRUTH_A_COMMIT` (:data:`TRUTH_A_ORIGIN`);
* **B**: the current calibration, the installed defaults of
  :class:`~hyst_plant_node.core.latm.LatmPreisachParams`.

A hybrid is a truth with one parameter group (:data:`GROUPS`) taken from
another. The groups are in the coordinates of ``hyst_calibrate_truth``'s
fit (:func:`fit_coordinates`): the six density and reversible parameters,
and the mean field as the fraction ``kappa = mean_field * 2 max f_u`` of its
well-posedness bound (the moving model is well posed for ``kappa < 1``). A
mean field in amperes does not carry over between densities: A's
0.7773 A on B's interaction density (``interaction_sigma`` 0.1496 A) is
``kappa`` = 3.3, an ill-posed model; as a fraction of the bound it is A's
mean-field strength on B's density. Taking the interaction sigma from
another truth therefore keeps the truth's own ``kappa`` (its mean field in
amperes scales with the sigma).
"""

from __future__ import annotations

import dataclasses
from typing import Mapping

from hyst_plant_node.core.hysteresis.preisach import interaction_peak
from hyst_plant_node.core.latm import LatmPreisachParams

#: The commit whose :class:`LatmPreisachParams` defaults are truth A.
TRUTH_A_COMMIT = "bed3409"
#: Where truth A comes from, as documents state it.
TRUTH_A_ORIGIN = (f"the first calibration of the Preisach truth: the defaults of "
                  f"`LatmPreisachParams` at commit {TRUTH_A_COMMIT} "
                  f"(`git show {TRUTH_A_COMMIT}:src/hyst_plant_node/hyst_plant_node/core/"
                  f"latm.py`), 54 of 55 characterisation loops within 10 % at that commit")
#: Truth A: the :class:`LatmPreisachParams` defaults at :data:`TRUTH_A_COMMIT` (the
#: fields not listed, e.g. ``eddy_coefficient`` 0, equal the installed defaults).
TRUTH_A: Mapping[str, float | str] = {
    "saturation_output": 0.574, "coercive_median": 0.01407, "coercive_log_sigma": 1.318,
    "interaction_density": "lorentzian", "interaction_sigma": 0.6522,
    "reversible_gain": 0.00659, "reversible_field": 0.01371, "mean_field": 0.7773,
}
#: Name of the mean field's coordinate: its fraction of the well-posedness bound.
KAPPA = "mean_field_fraction"
#: The coordinates of a truth (:func:`fit_coordinates`), ``hyst_calibrate_truth``'s order.
COORDINATES = ("saturation_output", "coercive_median", "coercive_log_sigma",
               "interaction_sigma", "reversible_gain", "reversible_field", KAPPA)
#: Parameter groups a hybrid takes from its donor, by name, in coordinates.
GROUPS: Mapping[str, tuple[str, ...]] = {
    "mean_field": (KAPPA,),
    "coercive": ("coercive_median", "coercive_log_sigma"),
    "interaction": ("interaction_sigma",),
    "reversible": ("reversible_gain", "reversible_field"),
    "saturation": ("saturation_output",),
}


def truth_a() -> LatmPreisachParams:
    """Truth A (:data:`TRUTH_A`) as a parameter set."""
    return LatmPreisachParams(**TRUTH_A)


def truth_b() -> LatmPreisachParams:
    """Truth B: the installed defaults of :class:`LatmPreisachParams`."""
    return LatmPreisachParams()


def truth_from(values: Mapping[str, float | str]) -> LatmPreisachParams:
    """A truth from its flattened fields (:func:`hyst_common.params.flatten`'s, e.g. read
    back from a JSON file)."""
    return LatmPreisachParams(**values)


def mean_field_fraction(p: LatmPreisachParams) -> float:
    """``kappa = mean_field * 2 max f_u``: the mean field's fraction of its bound."""
    return p.mean_field * 2.0 * interaction_peak(p)


def fit_coordinates(p: LatmPreisachParams) -> dict[str, float]:
    """A truth's coordinates (:data:`COORDINATES`): its parameters, the mean field as kappa."""
    values = {name: float(getattr(p, name)) for name in COORDINATES[:-1]}
    values[KAPPA] = mean_field_fraction(p)
    return values


def hybrid(base: LatmPreisachParams, donor: LatmPreisachParams,
           group: str) -> LatmPreisachParams:
    """``base`` with the coordinates of ``group`` (:data:`GROUPS`) taken from ``donor``.

    Parameters
    ----------
    base, donor : LatmPreisachParams
        Lorentzian or Gaussian truths (the interaction density is ``base``'s;
        both must have the same one).
    group : str
        A key of :data:`GROUPS`.

    Returns
    -------
    LatmPreisachParams
        Every other field ``base``'s (bit for bit); the mean field in amperes
        follows from the hybrid's kappa and interaction density when the
        group holds either.

    Raises
    ------
    KeyError
        An unknown group.
    ValueError
        The truths' interaction densities differ.
    """
    if group not in GROUPS:
        raise KeyError(f"unknown parameter group {group!r} (known: {', '.join(GROUPS)})")
    if base.interaction_density != donor.interaction_density:
        raise ValueError(f"hybrid of a {base.interaction_density} and a "
                         f"{donor.interaction_density} truth")
    given = fit_coordinates(donor)
    taken = {name: given[name] for name in GROUPS[group] if name != KAPPA}
    if KAPPA not in GROUPS[group] and "interaction_sigma" not in taken:
        return dataclasses.replace(base, **taken)  # the mean field stays, bit for bit
    kappa = given[KAPPA] if KAPPA in GROUPS[group] else mean_field_fraction(base)
    shape = dataclasses.replace(base, **taken, mean_field=0.0)
    return dataclasses.replace(shape, mean_field=kappa / (2.0 * interaction_peak(shape)))


__all__ = ["TRUTH_A", "TRUTH_A_COMMIT", "TRUTH_A_ORIGIN", "KAPPA", "COORDINATES", "GROUPS",
           "truth_a", "truth_b", "truth_from", "mean_field_fraction", "fit_coordinates", "hybrid"]
