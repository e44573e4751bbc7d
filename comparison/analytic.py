"""Analytic references for the comparison layer; defined once in cases.analytic."""
from cases.analytic import GRAVITY, FilmProfile, herschel_bulkley_film, newtonian_film

__all__ = ["GRAVITY", "FilmProfile", "herschel_bulkley_film", "newtonian_film"]
