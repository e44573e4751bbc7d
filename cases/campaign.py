"""Campaign files: which pairs to run, read into a checked list of concrete cases.

A campaign file (TOML) names groups; each group takes one case file, overrides
some of its tables, and sweeps slopes, seeds (ensembles: grain seeds, mud realizations) and one-at-a-time
relative changes of material parameters:

    name = "quick"
    description = "..."

    [execution]
    workers = 2              # Dask worker processes of a local cluster
    threads_per_case = 1     # numba threads (SPH) or MPI ranks (LIGGGHTS) per case

    [[group]]
    name = "mud"
    case = "mud_flume"       # shipped case name, or a path relative to this file
    slopes_deg = [6.0, 12.0] # or, for grains, calibrated_slopes = 9: that many slopes
                             # spread evenly over the range the case's calibration chose
    seeds = 1                # ensemble members per slope (dem.seed or sph.realization_seed)
    obstacle_height_m = 0.03 # optional: a fixed obstacle, no undisturbed run
    [group.overrides.sph]    # any case-file table: merged key by key, then checked
    particle_spacing_m = 0.005
    [group.material_factors] # each factor one extra case per slope (one at a time)
    yield_stress_pa = [0.8, 1.2]

Every error names the campaign key, the value and what is allowed, before any run.
"""
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path

from .case import case_from_dict, read_toml_file, shipped_case_path
from .fields import CaseError, check_name, shown
from .seeds import base_seed, ensemble_seeds

GROUP_KEYS = {"name", "case", "slopes_deg", "calibrated_slopes", "seeds", "obstacle_height_m",
              "overrides", "material_factors", "material_factor_slopes_deg"}
TOP_KEYS = {"name", "description", "execution", "group"}
EXECUTION_KEYS = {"workers", "threads_per_case"}
OVERRIDE_TABLES = {"material", "scene", "sph", "dem", "run"}
SLOPE_RANGE_DEG = (0.0, 60.0)
FACTOR_RANGE = (0.1, 10.0)
MAX_SEEDS = 1000


@dataclass(frozen=True)
class CampaignCase:
    """One pair of a campaign: its id (folder name), group, the case to run, and what
    was varied (ensemble member, material factor)."""

    case_id: str
    group: str
    case: object
    obstacle_height: float | None = None
    ensemble_member: int | None = None
    material_factor: tuple | None = None  # (case-file key, factor)
    # SPH wall-sensor thicknesses L_c in particle spacings (empty: the run's default,
    # cases.flume_sensors.DEFAULT_SENSOR_THICKNESS_SPACINGS); set by studies that
    # measure P_max at several L_c (comparison.runs.studies.convergence)
    sensor_thickness_spacings: tuple = ()


@dataclass(frozen=True)
class Campaign:
    name: str
    description: str
    workers: int
    threads_per_case: int
    cases: tuple = field(default_factory=tuple)
    source: str = ""


def _check_table(table, context):
    if not isinstance(table, dict):
        raise CaseError(f"{context} = {shown(table)}: not a table; allowed: a table "
                        f"([{context}] or {context} = {{ ... }})")
    return table


def _check_keys(table, allowed, context):
    _check_table(table, context)
    unknown = sorted(set(table) - allowed)
    if unknown:
        raise CaseError(f"{context}: unknown key(s) {', '.join(unknown)}; allowed: "
                        f"{', '.join(sorted(allowed))}")


def _whole(value, context, low, high):
    if isinstance(value, bool) or not isinstance(value, int) or not low <= value <= high:
        raise CaseError(f"{context} = {shown(value)}: allowed: a whole number from {low} to {high}")
    return value


def _numbers(values, context, low, high):
    if not isinstance(values, list) or not values:
        raise CaseError(f"{context} = {shown(values)}: allowed: a non-empty list of numbers")
    for v in values:
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not low <= v <= high:
            raise CaseError(f"{context}: value {shown(v)} out of range; allowed: {low:g} to "
                            f"{high:g}")
    return [float(v) for v in values]


def _merge(base, overrides, context):
    merged = {k: (dict(v) if isinstance(v, dict) else v) for k, v in base.items()}
    _check_table(overrides, context)
    for table, values in overrides.items():
        if table not in OVERRIDE_TABLES or not isinstance(values, dict):
            raise CaseError(f"{context}.{table}: allowed: tables "
                            f"{', '.join(sorted(OVERRIDE_TABLES))}")
        merged.setdefault(table, {}).update(values)
    return merged


def _case_table(reference, folder, context):
    path = Path(reference)
    if not path.is_absolute():
        path = folder / path
    if not path.exists():
        path = shipped_case_path(str(reference))
        if not path.exists():
            raise CaseError(f"{context} = {shown(reference)}: no such case file (relative to "
                            f"the campaign file) or shipped case")
    return read_toml_file(path, f"{context}: case file")


def _label(value):
    return f"{value:g}".replace(".", "p").replace("-", "m")


MAX_CALIBRATED_SLOPES = 100


def calibrated_slopes(case, group, context):
    """The slopes [deg] of a group's `calibrated_slopes = N`: N slopes evenly over the
    campaign slope range stored with the case's grain calibration (material.campaign_slope_
    min_deg to _max_deg, both ends included; N = 1: the middle), to 0.01 deg, so that a
    new calibration moves the campaign with it."""
    key = f"{context}.calibrated_slopes"
    if "slopes_deg" in group:
        raise CaseError(f"{context}: slopes_deg and calibrated_slopes both given; allowed: one "
                        f"of them")
    count = _whole(group["calibrated_slopes"], key, 1, MAX_CALIBRATED_SLOPES)
    material = case.material
    low = getattr(material, "campaign_slope_min_deg", None)
    high = getattr(material, "campaign_slope_max_deg", None)
    if low is None or high is None:
        raise CaseError(f"{key} = {count}: the case's material has no calibrated slope range "
                        f"(material.campaign_slope_min_deg / campaign_slope_max_deg, written "
                        f"by `flume calibrate CASE --store` for grains); allowed: slopes_deg "
                        f"= [...] instead")
    if count == 1:
        return [round(0.5 * (low + high), 2)]
    return [round(low + (high - low) * i / (count - 1), 2) for i in range(count)]


def _group_cases(group, folder, index):
    context = f"group[{index}]"
    _check_keys(group, GROUP_KEYS, context)
    name = group.get("name")
    check_name(f"{context}.name", name)
    context = f"group '{name}'"
    if "case" not in group:
        raise CaseError(f"{context}.case: missing; a shipped case name or a case file path")
    if not isinstance(group["case"], str) or not group["case"]:
        raise CaseError(f"{context}.case = {shown(group['case'])}: not a text; allowed: a "
                        f"shipped case name or a case file path")
    table = _merge(_case_table(group["case"], folder, f"{context}.case"),
                   group.get("overrides", {}), f"{context}.overrides")
    try:
        base = case_from_dict(table)
    except CaseError as err:
        raise CaseError(f"{context} (case {group['case']!r} with its overrides): {err}") from err
    if getattr(base.scene, "obstacle_position", None) is None:
        raise CaseError(f"{context}.case = {group['case']!r}: not a flume case; a campaign runs "
                        f"flume pairs")
    if base.scene.obstacle_height is not None and group.get("obstacle_height_m") is None:
        raise CaseError(f"{context}: scene.obstacle_height_m = {base.scene.obstacle_height!r} in "
                        f"case {group['case']!r}: a campaign pair sets the obstacle to H = h / "
                        f"0.86 from its undisturbed run; allowed: leave it out, or give the "
                        f"group obstacle_height_m for a fixed obstacle")
    if "calibrated_slopes" in group:
        slopes = calibrated_slopes(base, group, context)
    else:
        slopes = _numbers(group.get("slopes_deg", [base.scene.slope_deg]),
                          f"{context}.slopes_deg", *SLOPE_RANGE_DEG)
    members = _whole(group.get("seeds", 1), f"{context}.seeds", 1, MAX_SEEDS)
    obstacle = group.get("obstacle_height_m")
    if obstacle is not None:
        _numbers([obstacle], f"{context}.obstacle_height_m", 1e-6, 10.0)
    factors = group.get("material_factors", {})
    if not isinstance(factors, dict):
        raise CaseError(f"{context}.material_factors: allowed: a table of key = [factors]")
    material_keys = set(table["material"]) - {"kind"}
    for key, values in factors.items():
        if key not in material_keys:
            raise CaseError(f"{context}.material_factors.{key}: not a parameter of this "
                            f"material; allowed: {', '.join(sorted(material_keys))}")
        _numbers(values, f"{context}.material_factors.{key}", *FACTOR_RANGE)
    factor_slopes = _numbers(group.get("material_factor_slopes_deg", slopes),
                             f"{context}.material_factor_slopes_deg", *SLOPE_RANGE_DEG)
    # grains: dem.seed; mud: sph.realization_seed (round-off-sized start offsets)
    seed_table, seed_key = ("dem", "seed") if base.solver == "dem" else ("sph", "realization_seed")
    seeds = ensemble_seeds(base_seed(base), members) if members > 1 else [None]

    def build(slope, seed, member, factor):
        variant = _merge(table, {"scene": {"slope_deg": slope}}, context)
        label = f"{name}_{_label(slope)}deg"
        if factor is not None:
            key, value = factor
            variant["material"][key] = table["material"][key] * value
            label += f"_{key}_x{_label(value)}"
        if seed is not None and members > 1:
            variant[seed_table] = {**variant.get(seed_table, {}), seed_key: seed}
            label += f"_seed{member}"
        variant["name"] = label
        try:
            case = case_from_dict(variant)
        except CaseError as err:
            raise CaseError(f"{context}, case {label}: {err}") from err
        return CampaignCase(label, name, case, obstacle,
                            member if members > 1 else None, factor)

    out = []
    for slope in slopes:
        for member, seed in enumerate(seeds, start=1):
            out.append(build(slope, seed, member, None))
            if slope in factor_slopes:
                for key, values in factors.items():
                    for value in values:
                        if value != 1.0:
                            out.append(build(slope, seed, member, (key, float(value))))
    return out


def campaign_group(path_or_name, group_name):
    """One [[group]] table of a campaign file (a path or a shipped campaign name), as
    written; CaseError for an unknown group."""
    path = Path(path_or_name)
    if not path.exists():
        path = shipped_campaign_path(str(path_or_name))
    data = read_toml_file(path, "campaign file")
    groups = [g for g in data.get("group", []) if isinstance(g, dict)]
    for group in groups:
        if group.get("name") == group_name:
            return group
    raise CaseError(f"campaign {shown(str(path_or_name), 80)}: no group {shown(group_name)}; "
                    f"allowed: {', '.join(str(g.get('name')) for g in groups)}")


def group_overrides(path_or_name, group_name):
    """The override tables ({table: {key: value}}) of one group of a campaign file, as
    written (campaign_group)."""
    group = campaign_group(path_or_name, group_name)
    return {t: dict(v) for t, v in group.get("overrides", {}).items()}


def case_with_overrides(reference, *overrides, folder=Path(".")):
    """The case file `reference` (a shipped case name, or a path relative to folder) with
    each override table set ({table: {key: value}}) merged over it key by key in turn, as
    a campaign group's overrides are, then checked."""
    context = f"case {shown(str(reference), 80)}"
    table = _case_table(reference, Path(folder), context)
    for number, extra in enumerate(overrides, start=1):
        table = _merge(table, extra, f"{context}, overrides {number}")
    return case_from_dict(table)


def campaign_from_dict(data, folder=Path(".")):
    """Build a checked Campaign from a parsed campaign file."""
    _check_keys(data, TOP_KEYS, "campaign")
    name = data.get("name")
    check_name("campaign.name", name)
    if not isinstance(data.get("description", ""), str):
        raise CaseError(f"campaign.description = {shown(data['description'])}: not a text; "
                        f"allowed: a text")
    execution = data.get("execution", {})
    _check_keys(execution, EXECUTION_KEYS, "execution")
    workers = _whole(execution.get("workers", 1), "execution.workers", 1, 10_000)
    threads = _whole(execution.get("threads_per_case", 1), "execution.threads_per_case", 1, 1024)
    groups = data.get("group")
    if not isinstance(groups, list) or not groups or not all(isinstance(g, dict) for g in groups):
        raise CaseError("group: missing; a campaign needs at least one [[group]]")
    cases = [c for i, g in enumerate(groups) for c in _group_cases(g, Path(folder), i)]
    ids = [c.case_id for c in cases]
    repeated = sorted({i for i in ids if ids.count(i) > 1})
    if repeated:
        raise CaseError(f"campaign: case ids repeated: {', '.join(repeated)}; give the groups "
                        f"different names or slopes")
    return Campaign(name, str(data.get("description", "")), workers, threads, tuple(cases))


def shipped_campaign_path(name):
    filename = name if name.endswith(".toml") else name + ".toml"
    return Path(str(resources.files("cases") / "campaigns" / filename))


def load_campaign(path_or_name):
    """Load a campaign from a file path or a shipped campaign name (`quick`, `study`)."""
    path = Path(path_or_name)
    if not path.exists():
        path = shipped_campaign_path(str(path_or_name))
        if not path.exists():
            raise CaseError(f"campaign {shown(str(path_or_name), 80)}: no such file or shipped "
                            f"campaign")
    data = read_toml_file(path, "campaign file")
    campaign = campaign_from_dict(data, path.parent)
    return Campaign(campaign.name, campaign.description, campaign.workers,
                    campaign.threads_per_case, campaign.cases, str(path))


__all__ = ["Campaign", "CampaignCase", "campaign_from_dict", "campaign_group", "case_with_overrides",
           "group_overrides", "load_campaign"]
