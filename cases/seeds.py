"""Random seeds of LIGGGHTS decks (dem.seed): primes above 10000, and the seeds of an
ensemble's members.

A deck draws its own seeds as consecutive primes from dem.seed (a few dozen: one per
size-class template, the distribution, the bed's row offsets), so ensemble members
start SEED_STRIDE apart to keep their seed sets disjoint.
"""
import math

from .fields import CaseError

SMALLEST_SEED = 10007  # the smallest prime LIGGGHTS accepts (> 10000)
SEED_STRIDE = 1000


def is_prime(value):
    """True for a prime (trial division; seeds stay below 2**31)."""
    if value < 2:
        return False
    if value % 2 == 0:
        return value == 2
    return all(value % factor for factor in range(3, math.isqrt(value) + 1, 2))


def primes_from(start, count):
    """The `count` smallest primes >= max(start, 10007)."""
    out, candidate = [], max(int(start), SMALLEST_SEED)
    while len(out) < count:
        if is_prime(candidate):
            out.append(candidate)
        candidate += 1
    return out


def ensemble_seeds(base_seed, count, stride=SEED_STRIDE):
    """The `count` seeds of an ensemble: member k (k = 1..count) gets the smallest prime
    >= base_seed + stride (k - 1)."""
    if isinstance(count, bool) or not isinstance(count, int) or count < 1:
        raise CaseError(f"seeds = {count!r}: allowed: a whole number >= 1")
    return [primes_from(int(base_seed) + stride * k, 1)[0] for k in range(count)]


def base_seed(case):
    """The seed an ensemble of the case starts from: dem.seed (grains), else
    sph.realization_seed, else SMALLEST_SEED."""
    if case.dem is not None:
        return case.dem.seed
    return (case.sph.realization_seed if case.sph is not None else None) or SMALLEST_SEED
