"""The difference of two seed-ensemble means, judged against their seed spread."""
import math
from dataclasses import dataclass


@dataclass(frozen=True)
class EnsembleDifference:
    """difference = mean_a - mean_b (in the quantity's unit); standard_error: the
    combined standard error sqrt(sem_a^2 + sem_b^2) of that difference (same unit);
    standard_errors_apart: |difference| / standard_error (dimensionless; NaN where a
    standard error is not known, e.g. an ensemble of one seed)."""

    difference: float
    standard_error: float
    standard_errors_apart: float

    def as_dict(self):
        return {"difference": self.difference, "standard_error": self.standard_error,
                "standard_errors_apart": self.standard_errors_apart}


def ensemble_difference(mean_a, sem_a, mean_b, sem_b):
    """EnsembleDifference of ensemble a against ensemble b from each one's mean and
    standard error of the mean (independent ensembles, so the variances add). Two
    equal means with zero spread are 0 standard errors apart; unequal ones, infinitely
    many."""
    difference = float(mean_a) - float(mean_b)
    standard_error = math.hypot(float(sem_a), float(sem_b))
    if math.isnan(difference) or math.isnan(standard_error):
        apart = float("nan")
    elif standard_error > 0:
        apart = abs(difference) / standard_error
    else:
        apart = 0.0 if difference == 0 else float("inf")
    return EnsembleDifference(difference, standard_error, apart)
