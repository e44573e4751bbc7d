"""Whether a cheaper DEM contact integration (a softer normal stiffness kn, or a longer
time step for the same kn) leaves the measured quantities unchanged.

A quantity of a variant (a softer kn, a larger time-step fraction) is "unchanged"
against the reference (the study's kn at the shipped fraction) when both hold:

    |m_var - m_ref| <= SIGMAS sqrt(se_ref^2 + se_var^2)    (within the seeds' noise)
    |m_var - m_ref| <= RELATIVE |m_ref|                     (and small in itself)

m: the seed ensemble's mean, se: its standard error of the mean. Both conditions are
required: the first alone would pass any change hidden in a wide spread, the second
alone would pass a difference the seeds resolve. A standard error that is not finite
(one seed) leaves the first condition undecided, and an undecided quantity is not
unchanged.
"""
import math

SIGMAS = 2.0  # standard errors of the difference
RELATIVE = 0.05  # fraction of the reference mean


def unchanged(reference_mean, reference_se, variant_mean, variant_se, sigmas=SIGMAS,
              relative=RELATIVE):
    """True when the variant's mean is within `sigmas` standard errors of the difference
    AND within `relative` of the reference mean (module docstring); means and standard
    errors in the quantity's own unit. Any non-finite input gives False."""
    values = (reference_mean, reference_se, variant_mean, variant_se)
    if not all(isinstance(v, (int, float)) and math.isfinite(v) for v in values):
        return False
    difference = abs(variant_mean - reference_mean)
    noise = math.sqrt(reference_se ** 2 + variant_se ** 2)
    return difference <= sigmas * noise and difference <= relative * abs(reference_mean)


def resolved(reference_mean, reference_se, variant_mean, variant_se, sigmas=SIGMAS):
    """True when the seeds resolve a difference: |m_var - m_ref| > `sigmas` standard errors
    of the difference (a change, whatever its size). A quantity neither unchanged nor
    resolved is undecided: within the seeds' noise, but that noise is wider than the
    relative bound. Any non-finite input gives False."""
    values = (reference_mean, reference_se, variant_mean, variant_se)
    if not all(isinstance(v, (int, float)) and math.isfinite(v) for v in values):
        return False
    return abs(variant_mean - reference_mean) > sigmas * math.sqrt(reference_se ** 2
                                                                   + variant_se ** 2)


def stiffness_verdicts(statistics, reference_stiffness, quantities, sigmas=SIGMAS,
                       relative=RELATIVE):
    """Per stiffness kn [N/m] (or any other variant key: the study also keys a variant
    as (kn, time-step fraction)) other than the reference: whether every quantity at every
    slope is unchanged against the reference at the same slope.

    statistics: {(slope_deg, kn): {quantity: (mean, se)}}. Returns {kn: {"unchanged":
    bool, "checks": [{slope_deg, quantity, reference_mean, reference_se, variant_mean,
    variant_se, difference, relative_difference, noise, unchanged}]}}; a quantity or
    slope missing for the variant or the reference counts as not unchanged."""
    slopes = sorted({slope for slope, _ in statistics})
    stiffnesses = sorted({kn for _, kn in statistics if kn != reference_stiffness})
    verdicts = {}
    for kn in stiffnesses:
        checks = []
        for slope in slopes:
            reference = statistics.get((slope, reference_stiffness), {})
            variant = statistics.get((slope, kn), {})
            for quantity in quantities:
                m_ref, se_ref = reference.get(quantity, (math.nan, math.nan))
                m_var, se_var = variant.get(quantity, (math.nan, math.nan))
                difference = m_var - m_ref
                checks.append({
                    "slope_deg": slope, "quantity": quantity,
                    "reference_mean": m_ref, "reference_se": se_ref,
                    "variant_mean": m_var, "variant_se": se_var,
                    "difference": difference,
                    "relative_difference": difference / m_ref if m_ref else math.nan,
                    "noise": math.sqrt(se_ref ** 2 + se_var ** 2),
                    "unchanged": unchanged(m_ref, se_ref, m_var, se_var, sigmas, relative),
                    "resolved": resolved(m_ref, se_ref, m_var, se_var, sigmas)})
        verdicts[kn] = {"unchanged": bool(checks) and all(c["unchanged"] for c in checks),
                        "changed": any(c["resolved"] for c in checks), "checks": checks}
    return verdicts


def chosen_stiffness(verdicts, reference_stiffness):
    """The softest kn [N/m] that is unchanged in every quantity at every slope, walking
    down from the reference: a kn counts only when every kn between it and the reference
    is unchanged too (a softer kn that passes where a stiffer one failed passes by the
    seeds' chance). The reference kn when none is."""
    return _cheapest_unchanged(verdicts, reference_stiffness,
                               sorted((k for k in verdicts if k < reference_stiffness),
                                      reverse=True))


def chosen_time_step_fraction(verdicts, reference_fraction, collisions_pass=None):
    """The largest time-step fraction (dt / sqrt(m_min / kn)) that is unchanged in every
    quantity at every slope, walking up from the reference: as for chosen_stiffness, a
    fraction counts only when every fraction between it and the reference is unchanged
    too. verdicts: {fraction: verdict} at the reference kn; collisions_pass: {fraction:
    bool}, whether its binary collisions keep the restitution (a fraction missing from it
    or False stops the walk); None: not checked. The reference when none counts."""
    if collisions_pass is not None:
        verdicts = {f: {**v, "unchanged": v["unchanged"] and bool(collisions_pass.get(f))}
                    for f, v in verdicts.items()}
    return _cheapest_unchanged(verdicts, reference_fraction,
                               sorted(f for f in verdicts if f > reference_fraction))


def _cheapest_unchanged(verdicts, reference, cheaper_first):
    chosen = reference
    for variant in cheaper_first:
        if not verdicts[variant]["unchanged"]:
            break
        chosen = variant
    return chosen
