"""Calibrating the reconstruction: the reproduction's verdicts as the calibration's score.

The reproduction (:mod:`weaverbots.reproduce`) and the tuning
(:mod:`weaverbots.tuning`) share a layer and do not import each other. This
module sits above both and joins them for ``weaverbots reproduce
--calibrate``: the calibration (:func:`weaverbots.tuning.calibration.calibrate`)
searches the parameters the reproduction's provenance table marks as
reconstructed, scoring each candidate by the reproduction's own verdicts.

Example::

    from weaverbots.calibrate import calibrate_reconstruction

    res = calibrate_reconstruction("calibration", budget=8, trials=40)
    res.best, res.gained
"""

from __future__ import annotations

from pathlib import Path
from typing import Callable


def claims_hook(workers: int | None = None, engine: str | None = None) -> Callable:
    """The calibration's scoring hook, built from the reproduction.

    ``(overrides, seed, trials, layout_seed) -> (claim_score, {claim: verdict})``:
    the reproduction's verdicts on its coarse plan under one fixed random order.

    Parameters
    ----------
    workers : int, optional
        Local workers for the reproduction's sweeps.
    engine : str, optional
        ``fast`` or ``reference``.
    """
    from .reproduce import claim_score, evaluate_claims

    def hook(overrides, seed, trials, layout_seed):
        verdicts = evaluate_claims(overrides, seed=seed, trials=trials, layout="fixed", layout_seed=layout_seed,
                                   quick=True, workers=workers, engine=engine)
        return claim_score(verdicts), {v.claim: v.verdict for v in verdicts}

    return hook


def calibrate_reconstruction(out: str | Path | None, budget: int = 40, *, trials: int = 100, seed: int = 0,
                             confirm_trials: int | None = None, workers: int | None = None,
                             engine: str | None = None):
    """Calibrate the reconstructed parameters for the most claims holding under random orders.

    ``out`` receives the calibration's record and report (see
    :func:`weaverbots.tuning.calibration.calibrate`, whose result this returns);
    ``confirm_trials`` (default ``3 * trials``) are the trials per point of
    the selection and the confirmation.

    Parameters
    ----------
    out : str, Path or None
        The calibration's folder (None: nothing kept, nothing resumes).
    budget : int
        Candidates evaluated.
    trials : int
        Trials per point while searching.
    seed : int
        Root seed.
    confirm_trials : int, optional
        Trials per point of the selection and the confirmation (default ``3 * trials``).
    workers : int, optional
        Local workers.
    engine : str, optional
        ``fast`` or ``reference``.
    """
    from .reproduce.provenance import sources
    from .tuning.calibration import calibrate, reconstructed_parameters

    return calibrate(out, claims_hook(workers, engine), reconstructed_parameters(sources()), budget,
                     trials=trials, seed=seed, confirm_trials=3 * trials if confirm_trials is None else confirm_trials)
