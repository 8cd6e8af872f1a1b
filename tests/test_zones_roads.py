"""Functional zones, roads and the ground risk area, against shapely and by hand."""

from __future__ import annotations

import math

import geopandas as gpd
import numpy as np
import pytest
from shapely.geometry import LineString, MultiPolygon, Point, Polygon, box

from skyrisk.crs import metric_epsg
from skyrisk.models import (
    CAR_DIMENSIONS,
    DEFAULT_FLOWS,
    DEFAULT_SPEED_LIMITS_KMH,
    DEFAULT_WIDTHS,
    DEFAULT_ZONE_PRESET,
    DENSITY_WEIGHTS,
    LANE_WIDTH,
    OSM_HIGHWAY_CLASSES,
    OSM_TAG_PRECEDENCE,
    OSM_ZONE_TAGS,
    PERSON_DIMENSIONS,
    ROAD_CLASSES,
    ROAD_SHELTER_FACTOR,
    SHELTER_FACTORS,
    SKYRISK_TO_SU2022,
    SU2022_DENSITY_WEIGHTS,
    SU2022_GROUND_VEHICLE_SHELTER,
    SU2022_OSM_ZONE_TAGS,
    SU2022_PRESET,
    SU2022_ZONE_CLASSES,
    ZONE_CLASSES,
    ZonePreset,
    c_linear,
    cell_overlaps,
    dasymetric_densities,
    default_speed_limit,
    density_weight,
    downwind_unit,
    exposed_area,
    ground_risk_area,
    ground_risk_corners,
    ground_risk_parameters,
    ground_risk_rectangle,
    impact_probability,
    make_roads,
    make_zones,
    polygonal_part,
    preset_of_zones,
    reclassify_zones,
    relative_impact_speed,
    resolve_overlaps,
    resolved_density_weights,
    resolved_shelter_factors,
    road_overlaps,
    shelter_factor,
    validate_roads,
    validate_zones,
    vehicle_density,
    vehicles_in,
    with_grid_densities,
    zone_densities,
    zone_overlaps,
    zone_people_from_grid,
    zone_preset,
)
from skyrisk.osm import (
    osm_road_class,
    osm_zone_class,
    parse_maxspeed,
    parse_oneway,
    roads_from_osm,
    zones_from_osm,
)
from skyrisk.population import PopulationGrid

EPSG = 32633  # WGS 84 / UTM 33N
X0, Y0 = 500_000.0, 6_500_000.0


# --- coefficient tables --------------------------------------------------------------------------


def test_eight_classes_with_a_weight_and_a_shelter_each():
    assert len(ZONE_CLASSES) == 8 and len(set(ZONE_CLASSES)) == 8
    assert set(DENSITY_WEIGHTS) == set(ZONE_CLASSES) == set(SHELTER_FACTORS)
    assert all(w >= 0 for w in DENSITY_WEIGHTS.values())
    assert all(0 < c <= 1 for c in SHELTER_FACTORS.values())
    # every OSM mapping lands on a valid class, every key is tried
    assert set(OSM_ZONE_TAGS) == set(OSM_TAG_PRECEDENCE)
    assert {c for table in OSM_ZONE_TAGS.values() for c in table.values()} <= set(ZONE_CLASSES)
    assert density_weight("residential") == 1.0
    assert shelter_factor("green") == SHELTER_FACTORS["green"]


def test_the_papers_preset_tables_i_and_ii():
    """Su, Xu and Inalhan (DASC 2022) Tables I–II as entered in skyrisk.models.zone_presets (the CSV check is in
    tests/test_published_tables.py)."""
    p = zone_preset("su2022")
    assert p is SU2022_PRESET and zone_preset() is SU2022_PRESET and DEFAULT_ZONE_PRESET == "su2022"
    assert len(SU2022_ZONE_CLASSES) == 9 and SU2022_ZONE_CLASSES[0] == "none"
    assert math.fsum(SU2022_DENSITY_WEIGHTS.values()) == pytest.approx(1.0, abs=1e-15)
    assert p.labels["central_business_district"] == "Central Business District"
    assert density_weight("central_business_district") == 0.3 and shelter_factor("high_street_and_promenades") == 0.8
    assert SU2022_GROUND_VEHICLE_SHELTER == ROAD_SHELTER_FACTOR == 0.5
    # Table II as published, read with the cited fatality form (larger c, more shelter): a
    # business district is sheltered less than a high street, so its fatality is higher.
    from skyrisk.models import fatality_probability

    cbd = fatality_probability(597.0, shelter_factor("central_business_district"))
    street = fatality_probability(597.0, shelter_factor("high_street_and_promenades"))
    assert cbd > street and cbd == pytest.approx(0.0563, abs=1e-4) and street == pytest.approx(0.0172, abs=1e-4)
    # the classes of the two presets are disjoint, so zones tell their preset
    assert not set(SU2022_ZONE_CLASSES) & set(ZONE_CLASSES)
    assert zone_preset("skyrisk").classes == ZONE_CLASSES
    with pytest.raises(ValueError, match="zones_preset must be one of 'su2022', 'skyrisk'.*got 'modum'"):
        zone_preset("modum")
    # every OSM tag the project maps is mapped in both presets, to classes of the preset
    assert {(k, v) for k, t in SU2022_OSM_ZONE_TAGS.items() for v in t} == {
        (k, v) for k, t in OSM_ZONE_TAGS.items() for v in t}
    assert {c for t in SU2022_OSM_ZONE_TAGS.values() for c in t.values()} == set(SU2022_ZONE_CLASSES)
    assert set(SKYRISK_TO_SU2022) == set(ZONE_CLASSES) and set(SKYRISK_TO_SU2022.values()) <= set(SU2022_ZONE_CLASSES)


def test_user_presets_and_mixed_zones():
    mine = ZonePreset("mine", ("busy", "quiet"), {"busy": 3.0, "quiet": 1.0}, {"busy": 0.2, "quiet": 0.9})
    zones = make_zones([box(0, 0, 100, 100), box(100, 0, 400, 100)], ["busy", "quiet"], preset=mine)
    rho = dasymetric_densities(zones, 600.0, preset=mine)
    # Σ w·A = 3·1e4 + 1·3e4 = 6e4 → busy 3·600/6e4 = 0.03 /m², quiet 0.01 /m²
    assert rho == {"busy": pytest.approx(0.03, rel=1e-14), "quiet": pytest.approx(0.01, rel=1e-14)}
    assert shelter_factor("busy", preset=mine) == 0.2
    assert resolved_shelter_factors({"quiet": 0.5}, mine) == {"busy": 0.2, "quiet": 0.5}
    with pytest.raises(ValueError, match=r"zones.zone_class\[0\] must be a class of a zone preset.*got 'busy'"):
        validate_zones(zones)  # not a built-in preset's class
    with pytest.raises(ValueError, match=r"shelter_factors must give exactly the classes.*missing \['quiet'\]"):
        ZonePreset("bad", ("busy", "quiet"), {"busy": 1.0, "quiet": 1.0}, {"busy": 0.5})
    with pytest.raises(ValueError, match=r"density_weights\['busy'\] must be ≥ 0, got -1"):
        ZonePreset("bad", ("busy",), {"busy": -1}, {"busy": 0.5})
    with pytest.raises(ValueError, match=r"shelter_factors\['busy'\] must be in \(0, 1\], got 1.5"):
        ZonePreset("bad", ("busy",), {"busy": 1}, {"busy": 1.5})
    with pytest.raises(ValueError, match="at least one weight > 0"):
        ZonePreset("bad", ("busy",), {"busy": 0}, {"busy": 0.5})
    with pytest.raises(ValueError, match="unique"):
        ZonePreset("bad", ("busy", "busy"), {"busy": 1}, {"busy": 0.5})
    # zones of the two built-in presets cannot be mixed; the message says so
    with pytest.raises(ValueError, match=r"zone_class\[1\].*'skyrisk' preset's classes.*'su2022' preset: zones of two"):
        make_zones([box(0, 0, 1, 1), box(2, 0, 3, 1)], ["green", "victorian_terraces"])
    with pytest.raises(ValueError, match=r"zone_class\[0\] must be one of the 'su2022' preset's classes.*got 'green'"):
        make_zones([box(0, 0, 1, 1)], "green", preset="su2022")
    assert preset_of_zones(make_zones([box(0, 0, 1, 1)], "none")) is SU2022_PRESET
    paper = make_zones([box(0, 0, 1, 1)], "none")
    with pytest.raises(ValueError, match="only 'skyrisk' → 'su2022' has a mapping"):
        reclassify_zones(paper, "skyrisk")
    assert reclassify_zones(paper, "su2022")["zone_class"].tolist() == ["none"]


def test_population_share_reading_by_hand():
    # skyrisk weights residential 1, green 0.1; areas 1e4 and 3e4 m², T = 1100
    zones = make_zones([box(0, 0, 100, 100), box(100, 0, 400, 100)], ["residential", "green"])
    rel = dasymetric_densities(zones, 1100.0)
    share = dasymetric_densities(zones, 1100.0, reading="population_share")
    # relative: Σ w·A = 1e4 + 3e3 → 1100/1.3e4 and a tenth of it
    assert rel["residential"] == pytest.approx(1100 / 1.3e4, rel=1e-14) and rel["green"] == pytest.approx(110 / 1.3e4)
    # share: residential holds 1/1.1 of the people on 1e4 m², green 0.1/1.1 on 3e4 m²
    assert share["residential"] == pytest.approx(0.1, rel=1e-14)
    assert share["green"] == pytest.approx(100 / 3e4, rel=1e-14)
    assert share["water"] == 0.0  # absent
    with pytest.raises(ValueError, match="reading must be one of 'relative_density', 'population_share'"):
        dasymetric_densities(zones, 1.0, reading="share")
    # the paper's weights with every class present: exactly w_k·T / A_k
    geoms = [box(100 * k, 0, 100 * k + 10 * (k + 1), 100) for k in range(len(SU2022_ZONE_CLASSES))]
    paper = make_zones(geoms, list(SU2022_ZONE_CLASSES))
    share = dasymetric_densities(paper, 5000.0, reading="population_share")
    for cls, geom in zip(paper["zone_class"], paper.geometry):
        assert share[cls] == pytest.approx(SU2022_DENSITY_WEIGHTS[cls] * 5000.0 / geom.area, rel=1e-13)


@pytest.mark.parametrize("seed", range(6))
@pytest.mark.parametrize("reading", ["relative_density", "population_share"])
def test_both_readings_conserve_the_total_in_both_presets(seed, reading):
    rng = np.random.default_rng(seed)
    for preset in ("skyrisk", "su2022"):
        zones = _random_zones(rng, zone_preset(preset).classes)
        total = float(rng.uniform(10, 1e6))
        rho = dasymetric_densities(zones, total, reading=reading)
        people = math.fsum(rho[k] * a for k, a in zip(zones["zone_class"], zones.geometry.area))
        assert people == pytest.approx(total, rel=1e-12)
        dens = zone_densities(zones, total, reading=reading)
        assert float((dens * zones.geometry.area).sum()) == pytest.approx(total, rel=1e-12)


def test_synthetic_city_in_the_papers_classes():
    from skyrisk.scenarios import get_scenario

    city = get_scenario("synthetic-city")
    paper = city.zones_for("su2022")
    assert city.zones_for() is paper and city.zones_for("skyrisk") is city.zones
    assert preset_of_zones(paper) is SU2022_PRESET and paper.geom_equals(city.zones).all()
    assert set(paper["zone_class"]) == {"central_business_district", "victorian_terraces", "suburban_landscapes",
                                        "countryside_sceneries", "none"}
    # the documented readings of Table I on it (skyrisk.models.dasymetric.dasymetric_densities)
    rel = dasymetric_densities(paper, city.grid.total)
    share = dasymetric_densities(paper, city.grid.total, reading="population_share")
    assert rel["central_business_district"] * 1e6 == pytest.approx(11_187, abs=1)
    assert share["central_business_district"] * 1e6 == pytest.approx(20_177, abs=1)
    assert city.assess_layers()["zones"] is paper and city.assess_layers("skyrisk")["zones"] is city.zones


def test_unknown_zone_class_lists_the_valid_ones():
    with pytest.raises(ValueError, match="residential.*commercial.*transport") as exc:
        density_weight("slum")
    assert "'slum'" in str(exc.value)
    with pytest.raises(ValueError, match="zone_class"):
        shelter_factor("parking")
    with pytest.raises(ValueError, match=r"zones.zone_class\[1\].*residential.*got 'park'"):
        make_zones([box(0, 0, 1, 1), box(2, 0, 3, 1)], ["green", "park"])
    with pytest.raises(ValueError, match="weights key"):
        dasymetric_densities(make_zones([box(0, 0, 1, 1)], "green"), 10, weights={"forest": 1.0})


def test_bad_zone_frames():
    with pytest.raises(ValueError, match="GeoDataFrame"):
        validate_zones([box(0, 0, 1, 1)])
    with pytest.raises(ValueError, match="'zone_class' column"):
        validate_zones(gpd.GeoDataFrame({"cls": ["green"]}, geometry=[box(0, 0, 1, 1)]))
    with pytest.raises(ValueError, match="Polygon or MultiPolygon"):
        make_zones([LineString([(0, 0), (1, 1)])], "green")
    with pytest.raises(ValueError, match="not valid"):
        make_zones([Polygon([(0, 0), (2, 2), (2, 0), (0, 2)])], "green")  # bow tie
    with pytest.raises(ValueError, match="geographic"):
        make_zones([box(0, 0, 1, 1)], "green", crs=4326)
    with pytest.raises(ValueError, match=r"density\[0\] must be ≥ 0"):
        make_zones([box(0, 0, 1, 1)], "green", density=-1.0)
    with pytest.raises(ValueError, match="must not overlap.*resolve_overlaps"):
        make_zones([box(0, 0, 10, 10), box(5, 5, 15, 15)], ["green", "water"])
    # touching zones are fine
    assert len(make_zones([box(0, 0, 10, 10), box(10, 0, 20, 10)], ["green", "water"])) == 2


# --- zone overlaps and population ----------------------------------------------------------------


def test_zone_overlaps_against_shapely_by_hand():
    tri = Polygon([(20, 0), (40, 0), (20, 20)])
    ring = Polygon([(0, 20), (20, 20), (20, 40), (0, 40)], [[(5, 25), (15, 25), (15, 35), (5, 35)]])
    multi = MultiPolygon([box(30, 30, 35, 35), box(36, 30, 40, 34)])
    zones = make_zones([box(0, 0, 20, 20), tri, ring, multi], ["residential", "green", "water", "industrial"], crs=EPSG)
    area = box(10, 10, 38, 32)
    ov = zone_overlaps(zones, area).set_index("zone")
    # by hand: the box [10,20]×[10,20] of zone 0 = 100 m²; the triangle above y = 10 left of
    # x + y = 40 from x = 20: the trapezoid x ∈ [20, 30], y ∈ [10, 40 − x] = ∫(30 − x) = 50 m²;
    # the ring: [10, 20] × [20, 32] = 120 minus the hole [10, 15] × [25, 32] = 35 → 85 m²;
    # the multipolygon: [30, 35] × [30, 32] = 10 plus [36, 38] × [30, 32] = 4 → 14 m².
    assert ov.loc[0, "area_m2"] == pytest.approx(100.0, rel=1e-12)
    assert ov.loc[1, "area_m2"] == pytest.approx(50.0, rel=1e-12)
    assert ov.loc[2, "area_m2"] == pytest.approx(85.0, rel=1e-12)
    assert ov.loc[3, "area_m2"] == pytest.approx(14.0, rel=1e-12)
    for z, geom in enumerate(zones.geometry):
        assert ov.loc[z, "area_m2"] == pytest.approx(geom.intersection(area).area, rel=1e-12)
    assert list(ov["zone_class"]) == ["residential", "green", "water", "industrial"]
    assert zone_overlaps(zones, box(100, 100, 101, 101)).empty


def test_impact_probability_eq26_by_hand():
    assert impact_probability(0.002, 150.0, 1e-3) == pytest.approx(3e-4, rel=1e-14)
    np.testing.assert_allclose(impact_probability([0.0, 0.01], [10.0, 20.0], 0.5), [0.0, 0.1])
    with pytest.raises(ValueError, match="density must be finite and ≥ 0"):
        impact_probability(-0.1, 1.0, 1.0)
    with pytest.raises(ValueError, match="c_linear"):
        impact_probability(0.1, 1.0, math.nan)


def _random_zones(rng, classes=ZONE_CLASSES, n_side=6, cell=37.0):
    """Non-overlapping zones: a lattice of boxes with random insets, merged at random."""
    geoms, chosen = [], []
    for i in range(n_side):
        for j in range(n_side):
            if rng.random() < 0.15:
                continue
            inset = rng.uniform(0, 0.3) * cell
            geoms.append(box(X0 + j * cell + inset, Y0 - (i + 1) * cell + inset, X0 + (j + 1) * cell, Y0 - i * cell))
            chosen.append(str(rng.choice(classes)))
    return make_zones(geoms, chosen, crs=EPSG)


@pytest.mark.parametrize("seed", range(8))
def test_dasymetric_total_is_conserved(seed):
    rng = np.random.default_rng(seed)
    zones = _random_zones(rng)
    total = float(rng.uniform(10, 1e6))
    rho = dasymetric_densities(zones, total)
    people = sum(rho[k] * a for k, a in zip(zones["zone_class"], zones.geometry.area))
    assert people == pytest.approx(total, rel=1e-12)
    # the weights are relative densities
    assert rho["commercial"] / rho["residential"] == pytest.approx(DENSITY_WEIGHTS["commercial"], rel=1e-12)
    assert rho["water"] == 0.0
    # ρ_k = w_k·T / Σ_j w_j·A_j, written out
    weighted = sum(DENSITY_WEIGHTS[k] * a for k, a in zip(zones["zone_class"], zones.geometry.area))
    assert rho["industrial"] == pytest.approx(DENSITY_WEIGHTS["industrial"] * total / weighted, rel=1e-12)
    # per-zone densities, and custom weights conserve too
    dens = zone_densities(zones, total)
    assert float((dens * zones.geometry.area).sum()) == pytest.approx(total, rel=1e-12)
    w = {k: float(rng.uniform(0.1, 3)) for k in ZONE_CLASSES}
    rho2 = dasymetric_densities(zones, total, weights=w)
    assert sum(rho2[k] * a for k, a in zip(zones["zone_class"], zones.geometry.area)) == pytest.approx(total, rel=1e-12)


def test_dasymetric_by_hand_and_bad_totals():
    zones = make_zones([box(0, 0, 100, 100), box(100, 0, 200, 100)], ["residential", "green"])
    rho = dasymetric_densities(zones, 1100.0)
    # Σ w·A = 1·1e4 + 0.1·1e4 = 1.1e4 → residential 0.1 /m², green 0.01 /m²
    assert rho["residential"] == pytest.approx(0.1, rel=1e-14)
    assert rho["green"] == pytest.approx(0.01, rel=1e-14)
    with pytest.raises(ValueError, match="regional_total must be ≥ 0"):
        dasymetric_densities(zones, -5)
    with pytest.raises(ValueError, match="every class present in the zones has weight 0"):
        dasymetric_densities(make_zones([box(0, 0, 1, 1)], "water"), 10.0)
    assert dasymetric_densities(make_zones([box(0, 0, 1, 1)], "water"), 0.0)["water"] == 0.0
    with pytest.raises(ValueError, match="regional_total is required"):
        zone_densities(zones)


def test_zone_people_from_grid_exact_overlay():
    rng = np.random.default_rng(3)
    grid = PopulationGrid(rng.gamma(1.0, 10.0, (7, 9)), X0, Y0, 10.0, EPSG)
    zones = make_zones(
        [
            box(X0 + 3.3, Y0 - 41.7, X0 + 27.1, Y0 - 12.2),
            Polygon([(X0 + 40, Y0 - 5), (X0 + 85, Y0 - 20), (X0 + 52, Y0 - 66)]),
            box(X0 - 50, Y0 - 100, X0 + 2, Y0 - 60),  # mostly outside the grid
        ],
        ["residential", "commercial", "green"],
        crs=EPSG,
    )
    got = zone_people_from_grid(zones, grid)
    for z, geom in enumerate(zones.geometry):
        expected = 0.0
        for i in range(7):
            for j in range(9):
                cell = box(X0 + j * 10, Y0 - (i + 1) * 10, X0 + (j + 1) * 10, Y0 - i * 10)
                expected += grid.people[i, j] * cell.intersection(geom).area / 100.0
        assert got[z] == pytest.approx(expected, rel=1e-10, abs=1e-12)
    dens = with_grid_densities(zones, grid)["density"].to_numpy()
    np.testing.assert_allclose(dens, got / zones.geometry.area.to_numpy(), rtol=1e-14)
    # zones tiling the whole grid hold all its people
    tiles = make_zones([box(X0, Y0 - 70, X0 + 45, Y0), box(X0 + 45, Y0 - 70, X0 + 90, Y0)], "residential", crs=EPSG)
    assert zone_people_from_grid(tiles, grid).sum() == pytest.approx(grid.total, rel=1e-12)


def test_shared_zone_helpers_by_hand():
    """The helpers that skyrisk.assessment.risk and skyrisk.scenarios.helsinki use, on cases a person can check."""
    grid = PopulationGrid(np.ones((3, 4)), X0, Y0, 10.0, EPSG)
    rows, cols, areas = cell_overlaps(box(X0 + 5, Y0 - 25, X0 + 20, Y0 - 10), grid)  # edges on cell lines at 10, 20
    assert sorted(zip(rows.tolist(), cols.tolist(), areas.tolist())) == [(1, 0, 50.0), (1, 1, 100.0), (2, 0, 25.0),
                                                                         (2, 1, 50.0)]
    assert cell_overlaps(box(X0 + 100, Y0, X0 + 110, Y0 + 10), grid)[2].size == 0  # outside the grid
    assert resolved_density_weights(preset="skyrisk") == DENSITY_WEIGHTS
    assert resolved_shelter_factors(preset="skyrisk") == SHELTER_FACTORS
    w = resolved_density_weights({"green": 7.0}, "skyrisk")
    assert w["green"] == 7.0 and all(w[k] == DENSITY_WEIGHTS[k] for k in ZONE_CLASSES if k != "green")
    assert w is not DENSITY_WEIGHTS and DENSITY_WEIGHTS["green"] != 7.0
    with pytest.raises(ValueError, match="must lie in"):
        resolved_shelter_factors({"green": 0.0}, "skyrisk")
    assert metric_epsg(None) is None and metric_epsg(EPSG) == EPSG and metric_epsg(f"EPSG:{EPSG}") == EPSG
    with pytest.raises(ValueError, match="^zones.crs: "):
        metric_epsg(4326, "zones.crs")
    square = box(0, 0, 1, 1)
    assert polygonal_part(square) is square and polygonal_part(None).is_empty
    mixed = square.intersection(box(1, 0, 2, 1)).union(box(5, 5, 6, 6))  # a line and a square
    assert polygonal_part(mixed).equals(box(5, 5, 6, 6))


def test_resolve_overlaps_smallest_wins():
    frame = gpd.GeoDataFrame(
        {"zone_class": ["residential", "education", "water"]},
        geometry=[box(0, 0, 100, 100), box(10, 10, 40, 40), box(30, 30, 50, 50)],
        crs=f"EPSG:{EPSG}",
    )
    out = resolve_overlaps(frame)
    assert list(out["zone_class"]) == ["residential", "education", "water"]
    areas = out.geometry.area.to_numpy()
    # water 400 m² whole; education 900 − its 100 m² under the water; residential the rest
    np.testing.assert_allclose(areas, [10_000 - 900 - 400 + 100, 800, 400], rtol=1e-12)
    assert validate_zones(out) is not None  # no overlaps left


# --- OpenStreetMap ---------------------------------------------------------------------------------


def test_osm_tag_mapping():
    def sky(tags):
        return osm_zone_class(tags, "skyrisk")

    assert sky({"landuse": "residential"}) == "residential"
    assert sky({"landuse": "retail"}) == "commercial"
    assert sky({"amenity": "hospital", "landuse": "residential"}) == "medical"
    assert sky({"building": "yes", "landuse": "industrial"}) == "industrial"  # yes says nothing
    assert sky({"building": "apartments", "landuse": "commercial"}) == "residential"
    assert sky({"leisure": "park"}) == "green"
    assert sky({"natural": "water"}) == "water"
    assert sky({"amenity": "school;kindergarten"}) == "education"
    assert sky({"amenity": " Parking "}) == "transport"
    assert sky({"amenity": float("nan"), "natural": "wood"}) == "green"
    assert sky({"landuse": "military"}) is None
    assert sky({"highway": "primary"}) is None
    assert sky({}) is None
    # the paper's classes (the default), by this project's mapping
    assert osm_zone_class({"landuse": "residential"}) == "suburban_landscapes"
    assert osm_zone_class({"building": "apartments", "landuse": "commercial"}) == "victorian_terraces"
    assert osm_zone_class({"building": "office"}) == "central_business_district"
    assert osm_zone_class({"landuse": "retail"}) == "high_street_and_promenades"
    assert osm_zone_class({"amenity": "place_of_worship"}) == "the_old_town"
    assert osm_zone_class({"railway": "station"}) == "railway_buzz"
    assert osm_zone_class({"leisure": "marina"}) == "waterside_settings"
    assert osm_zone_class({"leisure": "park"}) == "countryside_sceneries"
    assert osm_zone_class({"natural": "water"}) == "none"
    assert osm_zone_class({"landuse": "military"}) is None
    with pytest.raises(ValueError, match="preset must be one of 'su2022', 'skyrisk'.*got 'modum'"):
        osm_zone_class({"landuse": "residential"}, "modum")


def _lonlat_box(lon, lat, dlon, dlat):
    return box(lon, lat, lon + dlon, lat + dlat)


def test_zones_from_osm_extract():
    lon, lat = 16.18, 58.59
    features = gpd.GeoDataFrame(
        {
            "landuse": ["residential", None, None, "grass", None],
            "amenity": [None, "school", None, None, None],
            "building": [None, "yes", None, None, None],
            "natural": [None, None, None, None, "water"],
            "leisure": [None, None, "park", None, None],
        },
        geometry=[
            _lonlat_box(lon, lat, 0.01, 0.005),
            _lonlat_box(lon + 0.002, lat + 0.001, 0.001, 0.001),  # school inside the residential area
            _lonlat_box(lon + 0.02, lat, 0.004, 0.004),
            LineString([(lon, lat), (lon + 0.01, lat)]),  # not a polygon: skipped
            _lonlat_box(lon + 0.021, lat + 0.001, 0.001, 0.001),  # pond in the park
        ],
        crs="EPSG:4326",
    )
    zones = zones_from_osm(features, preset="skyrisk")
    assert zones.crs.to_epsg() == 32633
    assert sorted(zones["zone_class"]) == ["education", "green", "residential", "water"]
    assert dict(zip(zones["zone_class"], zones["osm_tag"]))["education"] == "amenity=school"
    validate_zones(zones)  # no overlaps after resolving
    proj = features.to_crs(epsg=32633)
    res = zones[zones["zone_class"] == "residential"].geometry.area.iloc[0]
    assert res == pytest.approx(proj.geometry.area[0] - proj.geometry.area[1], rel=1e-9)
    green = zones[zones["zone_class"] == "green"].geometry.area.iloc[0]
    assert green == pytest.approx(proj.geometry.area[2] - proj.geometry.area[4], rel=1e-9)
    with pytest.raises(ValueError, match="no polygon carries a tag"):
        zones_from_osm(features.iloc[[3]])
    # the paper's classes: the same polygons, classed by SU2022_OSM_ZONE_TAGS, and the same as
    # reclassifying this project's zones by their osm_tag
    paper = zones_from_osm(features)
    assert sorted(paper["zone_class"]) == ["countryside_sceneries", "none", "suburban_landscapes", "suburban_landscapes"]
    assert paper.geom_equals(zones).all() and list(paper["osm_tag"]) == list(zones["osm_tag"])
    again = reclassify_zones(zones, "su2022")
    assert list(again["zone_class"]) == list(paper["zone_class"]) and again.geom_equals(paper).all()


def test_roads_from_osm_tags():
    lon, lat = 16.18, 58.59
    ways = gpd.GeoDataFrame(
        {
            "highway": ["primary", "motorway_link", "footway", "residential", "secondary"],
            "maxspeed": ["50", None, None, "20 mph", "DE:zone30"],
            "oneway": [None, None, None, "-1", "no"],
            "lanes": [None, "1", None, None, "3"],
        },
        geometry=[
            LineString([(lon, lat), (lon + 0.01, lat)]),
            LineString([(lon, lat + 0.01), (lon + 0.01, lat + 0.01)]),
            LineString([(lon, lat + 0.02), (lon + 0.01, lat + 0.02)]),
            LineString([(lon, lat + 0.03), (lon + 0.01, lat + 0.03)]),  # drawn west → east, traffic east → west
            LineString([(lon, lat + 0.04), (lon, lat + 0.05)]),
        ],
        crs="EPSG:4326",
    )
    roads = roads_from_osm(ways)
    assert roads.crs.to_epsg() == 32633
    by = roads.set_index("road_id")
    assert 2 not in by.index  # the footway is not a road
    assert by.loc[0, "road_class"] == "primary" and by.loc[0, "speed_m_s"] == pytest.approx(50 / 3.6)
    assert not by.loc[0, "oneway"] and by.loc[0, "width_m"] == DEFAULT_WIDTHS["primary"]
    assert by.loc[1, "road_class"] == "motorway" and bool(by.loc[1, "oneway"])  # implied by motorway_link
    assert by.loc[1, "width_m"] == LANE_WIDTH
    assert by.loc[1, "speed_m_s"] == pytest.approx(DEFAULT_SPEED_LIMITS_KMH["motorway"] / 3.6)
    assert by.loc[3, "speed_m_s"] == pytest.approx(20 * 0.44704)
    assert bool(by.loc[3, "oneway"]) and abs(by.loc[3, "heading_deg"] - 270.0) < 2.0  # reversed (UTM convergence ≈ 1°)
    assert abs(by.loc[0, "heading_deg"] - 90.0) < 2.0
    assert by.loc[4, "speed_m_s"] == pytest.approx(30 / 3.6) and by.loc[4, "width_m"] == 3 * LANE_WIDTH
    assert by.loc[4, "flow_veh_h"] == DEFAULT_FLOWS["secondary"]


def test_osm_highway_and_maxspeed_parsing():
    assert set(OSM_HIGHWAY_CLASSES.values()) <= set(ROAD_CLASSES)
    assert osm_road_class("trunk_link") == "trunk"
    assert osm_road_class("cycleway") is None and osm_road_class(None) is None
    assert parse_maxspeed("50") == pytest.approx(50 / 3.6)
    assert parse_maxspeed("30 mph") == pytest.approx(30 * 0.44704)
    assert parse_maxspeed("10 knots") == pytest.approx(10 * 1852 / 3600)
    assert parse_maxspeed("80;60") == pytest.approx(80 / 3.6)
    assert parse_maxspeed("DE:zone:30") == pytest.approx(30 / 3.6)
    assert parse_maxspeed("FR:urban") == pytest.approx(50 / 3.6)
    assert parse_maxspeed("walk") == pytest.approx(5 / 3.6)
    for value in ("none", "signals", "DE:motorway", None, float("nan"), ""):
        assert parse_maxspeed(value) is None
    with pytest.raises(ValueError, match="maxspeed must be > 0"):
        parse_maxspeed("0")
    assert parse_oneway("yes") == (True, False)
    assert parse_oneway("-1") == (True, True)
    assert parse_oneway("no", "motorway") == (False, False)
    assert parse_oneway(None, "motorway") == (True, False)
    assert parse_oneway(None, "primary", "roundabout") == (True, False)
    assert parse_oneway(None, "primary") == (False, False)


# --- roads ---------------------------------------------------------------------------------------


def test_vehicle_density_is_flow_over_speed():
    # 600 vehicles/h at 60 km/h: 10 vehicles per km
    assert vehicle_density(600.0, 60 / 3.6) == pytest.approx(0.01, rel=1e-14)
    np.testing.assert_allclose(vehicle_density([0.0, 1800.0], 10.0), [0.0, 0.05])
    with pytest.raises(ValueError, match="flow must be finite and ≥ 0"):
        vehicle_density(-1.0, 10.0)
    with pytest.raises(ValueError, match="speed must be finite and > 0"):
        vehicle_density(100.0, 0.0)


def test_road_overlap_and_vehicles_by_hand():
    roads = make_roads([LineString([(0, 0), (100, 0)])], "primary", crs=EPSG)
    assert len(roads) == 1 and roads.geometry.iloc[0].equals(box(0, -5, 100, 5))  # width 10 m
    area = box(10, -20, 30, 20)
    ov = road_overlaps(roads, area)
    assert ov["area_m2"].iloc[0] == pytest.approx(200.0, rel=1e-12)  # 20 m × 10 m
    # two-way primary: 2 directions × 0.01 vehicles/m over 20 m of road
    assert vehicles_in(roads, area) == pytest.approx(0.4, rel=1e-12)
    one = make_roads([LineString([(0, 0), (100, 0)])], "primary", oneway=True, crs=EPSG)
    assert vehicles_in(one, area) == pytest.approx(0.2, rel=1e-12)
    # a custom flow and speed: 360 vehicles/h at 10 m/s → 0.01 vehicles/m per direction
    custom = make_roads([LineString([(0, 0), (100, 0)])], "service", width=4.0, speed=10.0, flow=360.0, crs=EPSG)
    assert custom["density_veh_m"].iloc[0] == pytest.approx(0.01)
    assert vehicles_in(custom, area) == pytest.approx(0.4, rel=1e-12)
    # against shapely by hand for an oblique area
    tilted = Polygon([(20, -30), (60, 10), (50, 20), (10, -20)])
    assert road_overlaps(roads, tilted)["area_m2"].sum() == pytest.approx(
        tilted.intersection(box(0, -5, 100, 5)).area, rel=1e-12
    )
    assert vehicles_in(roads, box(200, 200, 300, 300)) == 0.0


def test_bent_road_pieces_keep_length_times_width():
    line = LineString([(0, 0), (50, 0), (80, 40), (80, 90)])
    roads = make_roads([line], "residential", crs=EPSG)
    assert len(roads) == 3
    assert roads["length_m"].sum() == pytest.approx(line.length, rel=1e-14)
    assert roads.geometry.area.sum() == pytest.approx(line.length * DEFAULT_WIDTHS["residential"], rel=1e-12)
    np.testing.assert_allclose(roads["heading_deg"], [90.0, math.degrees(math.atan2(30, 40)), 0.0], atol=1e-12)
    # every vehicle on the road is inside a polygon covering it all
    big = box(-100, -100, 200, 200)
    k = default_speed_limit("residential")
    assert vehicles_in(roads, big) == pytest.approx(2 * DEFAULT_FLOWS["residential"] / (3600 * k) * line.length, rel=1e-12)


def test_bad_road_input():
    line = LineString([(0, 0), (10, 0)])
    with pytest.raises(ValueError, match=r"width\[0\] must be > 0"):
        make_roads([line], "primary", width=-3.0)
    with pytest.raises(ValueError, match=r"speed\[0\] must be > 0"):
        make_roads([line], "primary", speed=0.0)
    with pytest.raises(ValueError, match=r"flow\[0\] must be ≥ 0"):
        make_roads([line], "primary", flow=-10.0)
    with pytest.raises(ValueError, match="road classes.*motorway.*got 'footway'"):
        make_roads([line], "footway")
    with pytest.raises(ValueError, match="LineString"):
        make_roads([Point(0, 0)], "primary")
    with pytest.raises(ValueError, match="one value or one per road"):
        make_roads([line, line], "primary", width=[5.0])
    roads = make_roads([line], "primary")
    bad = roads.copy()
    bad["density_veh_m"] = -0.5
    with pytest.raises(ValueError, match=r"density_veh_m\[0\] must be finite and ≥ 0"):
        validate_roads(bad)
    with pytest.raises(ValueError, match="columns"):
        validate_roads(roads.drop(columns="speed_m_s"))


def test_relative_impact_speed_by_hand():
    vz = 20.0
    # same direction, same speed: only the fall is left
    assert relative_impact_speed(10.0, vz, 90.0, 10.0, 90.0) == pytest.approx(vz, rel=1e-14)
    # head-on: horizontal speeds add
    assert relative_impact_speed(10.0, vz, 0.0, 15.0, 180.0) == pytest.approx(math.hypot(vz, 25.0), rel=1e-14)
    # crossing at right angles: Pythagoras in three dimensions
    assert relative_impact_speed(3.0, 12.0, 0.0, 4.0, 90.0) == pytest.approx(13.0, rel=1e-14)
    # a parked car sees the drone's own speed
    assert relative_impact_speed(6.5, vz, 37.0, 0.0, 123.0) == pytest.approx(math.hypot(6.5, vz), rel=1e-14)
    # overtaking car: |v_h − v_c|
    assert relative_impact_speed(5.0, 0.0, 45.0, 25.0, 45.0) == pytest.approx(20.0, rel=1e-12)
    np.testing.assert_allclose(relative_impact_speed(10.0, 0.0, 0.0, 10.0, [0.0, 180.0]), [0.0, 20.0], atol=1e-12)
    with pytest.raises(ValueError, match="car_speed"):
        relative_impact_speed(1.0, 1.0, 0.0, -1.0, 0.0)
    assert ROAD_SHELTER_FACTOR == 0.5


# --- ground risk area -----------------------------------------------------------------------------


def test_ground_risk_rectangle_is_the_flat_capped_buffer():
    a, b = (X0 + 10.0, Y0 - 20.0), (X0 + 310.0, Y0 - 420.0)
    rect = ground_risk_rectangle(a, b, 25.0)
    ref = LineString([a, b]).buffer(25.0, cap_style="flat")
    assert rect.area == pytest.approx(2 * 25.0 * 500.0, rel=1e-12)
    assert rect.symmetric_difference(ref).area < 1e-6
    # a hover: the square of side 2r around the point
    sq = ground_risk_rectangle(a, a, 5.0)
    assert sq.equals(box(a[0] - 5, a[1] - 5, a[0] + 5, a[1] + 5))


def test_ground_risk_area_moves_downwind():
    a, b = (X0, Y0), (X0 + 400.0, Y0)
    calm = ground_risk_area(a, b, "delivery_drone", 50.0)
    p = ground_risk_parameters("delivery_drone", 50.0, 8.0)
    assert p.drift_m > 0
    assert downwind_unit(0.0) == pytest.approx((0.0, -1.0))
    # wind from the north: the area moves south by the drift, its width stays 2·L_threat
    north = ground_risk_area(a, b, "delivery_drone", 50.0, wind_speed=8.0, wind_from=0.0)
    assert north.area == pytest.approx(calm.area, rel=1e-12)
    cx, cy = north.centroid.x - calm.centroid.x, north.centroid.y - calm.centroid.y
    assert cx == pytest.approx(0.0, abs=1e-6) and cy == pytest.approx(-p.drift_m, rel=1e-9)
    lt = p.half_width_m
    assert north.bounds == pytest.approx((X0, Y0 - lt - p.drift_m, X0 + 400.0, Y0 + lt - p.drift_m), abs=1e-6)
    # from the east it moves west, from the south-west towards the north-east
    east = ground_risk_area(a, b, "delivery_drone", 50.0, wind_speed=8.0, wind_from=90.0)
    assert east.centroid.x - calm.centroid.x == pytest.approx(-p.drift_m, rel=1e-9)
    sw = ground_risk_area(a, b, "delivery_drone", 50.0, wind_speed=8.0, wind_from=225.0)
    s = p.drift_m / math.sqrt(2)
    assert (sw.centroid.x - calm.centroid.x, sw.centroid.y - calm.centroid.y) == pytest.approx((s, s), rel=1e-9)
    # the corners are the calm ones translated
    np.testing.assert_allclose(
        ground_risk_corners(a, b, lt, p.drift_m, 0.0), np.asarray(calm.exterior.coords)[:4] + [0.0, -p.drift_m], atol=1e-9
    )


def test_ground_risk_area_half_width_is_the_threat_distance():
    from skyrisk.models import descent

    d = descent("delivery_drone", 50.0)
    p = ground_risk_parameters("delivery_drone", 50.0)
    assert p.half_width_m == pytest.approx(d.threat_distance_m, rel=1e-14)
    assert p.impact_energy_j == pytest.approx(d.impact_energy_j, rel=1e-14)
    glide = ground_risk_parameters("small_fixed_wing", 100.0)
    assert glide.half_width_m == pytest.approx(100.0 * 10.0, rel=1e-12)  # H·K, K = 10
    with pytest.raises(ValueError, match="half_width must be a finite number > 0"):
        ground_risk_corners((0, 0), (1, 0), 0.0)
    with pytest.raises(ValueError, match="wind_speed"):
        ground_risk_area((0, 0), (1, 0), "delivery_drone", 50.0, wind_speed=-1.0)
    with pytest.raises(ValueError, match="start"):
        ground_risk_corners((0, math.nan), (1, 0), 1.0)


def test_exposed_area_and_c_linear_by_hand():
    # vertical impact: the disc of radius r_t + r_v
    assert exposed_area(0.3, 0.3, 1.8, math.inf) == pytest.approx(math.pi * 0.36, rel=1e-14)
    # 45°: plus 2·(r_t + r_v)·h_t
    assert exposed_area(0.3, 0.3, 1.8, 1.0) == pytest.approx(math.pi * 0.36 + 2 * 0.6 * 1.8, rel=1e-14)
    p = ground_risk_parameters("delivery_drone", 50.0)
    reach = 0.3 + PERSON_DIMENSIONS["radius"]
    expected = math.pi * reach**2 + 2 * reach * PERSON_DIMENSIONS["height"] * p.horizontal_speed_m_s / p.vertical_speed_m_s
    assert p.person_exposed_area_m2 == pytest.approx(expected, rel=1e-12)
    assert p.horizontal_speed_m_s == pytest.approx(6.5, rel=1e-12)
    car = 0.3 + CAR_DIMENSIONS["radius"]
    assert p.car_exposed_area_m2 == pytest.approx(
        math.pi * car**2 + 2 * car * CAR_DIMENSIONS["height"] * 6.5 / p.vertical_speed_m_s, rel=1e-12
    )
    assert c_linear(2.0, 400.0) == 0.005
    with pytest.raises(ValueError, match="ground_risk_area_m2 must be a finite number > 0"):
        c_linear(1.0, 0.0)
    with pytest.raises(ValueError, match="tan_impact_angle"):
        exposed_area(0.3, 0.3, 1.8, 0.0)


def test_scenario_preset_zones_must_match_its_zones():
    from skyrisk.scenarios import Scenario, get_scenario

    city = get_scenario("synthetic-city")
    args = ("x", "x", city.grid, city.start, city.goal, 100.0, 65.0)
    with pytest.raises(ValueError, match="preset_zones keys must be among 'su2022', 'skyrisk'; got 'modum'"):
        Scenario(*args, zones=city.zones, preset_zones={"modum": city.zones})
    with pytest.raises(ValueError, match=r"preset_zones\['su2022'\] must be the scenario's zones.*3 zones against 27"):
        Scenario(*args, zones=city.zones, preset_zones={"su2022": city.zones_for("su2022").iloc[:3]})
    with pytest.raises(ValueError, match=r"preset_zones\['su2022'\] holds classes of the 'skyrisk' preset"):
        Scenario(*args, zones=city.zones, preset_zones={"su2022": city.zones})
    bare = Scenario(*args)
    assert bare.zones_for("su2022") is None and bare.assess_layers()["zones"] is None
