"""The site planner (``ringdot plan``): bad zones, suggestions and the Monte Carlo check."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
import yaml
from ringdot.camera import equidistant
from ringdot.cli.main import main
from ringdot.errors import FormatError
from ringdot.formats.camera import write_camera
from ringdot.formats.obstacles import Obstacle, read_obstacles
from ringdot.planning import PlanConfig, check_cells, plan_site, sample_cells
from ringdot.planning.plan import COLLINEAR, OK, TOO_FEW
from ringdot.planning.visibility import blocked, view_limit

CAMERA = equidistant(320, 256, 185.0)
# a hall under a 4 m beacon grid and, east of it, a corridor with one row of beacons
HALL = [(x, y, 5.0) for x in (0.0, 4.0, 8.0, 12.0) for y in (0.0, 4.0, 8.0, 12.0)]
ROW = [(x, 6.0, 5.0) for x in np.arange(15.0, 34.0, 3.0)]
LAYOUT = np.array(HALL + ROW)
CONFIG = PlanConfig(min_elevation=math.radians(25.0), area=(0.0, 0.0, 33.0, 12.0), grid_step=1.0)


@pytest.fixture(scope="module")
def plan():
    return plan_site(LAYOUT, CAMERA, CONFIG)


def _corridor(plan) -> np.ndarray:
    return plan.cells[:, 0] >= 24.0  # where no hall beacon is in view any more


def test_collinear_row_zone_is_flagged_and_the_suggestions_remove_it(plan):
    status = plan.coverage.status
    corridor = _corridor(plan)
    # under the row's last beacon only two others count (RBL skips the one straight above)
    assert np.all(np.isin(status[corridor], (COLLINEAR, TOO_FEW)))
    assert np.mean(status[corridor] == COLLINEAR) > 0.95
    hall = (plan.cells[:, 0] <= 12.0) & (plan.cells[:, 1] >= 2) & (plan.cells[:, 1] <= 10)
    assert np.all(status[hall] == OK)
    assert plan.suggestions and plan.after.bad.sum() == 0
    assert np.all(plan.after.status[corridor] == OK)
    # the first suggestion is off the row (that is what breaks the collinearity) and fixes most
    first = plan.suggestions[0]
    assert abs(first.position[1] - 6.0) >= 0.5 and first.fixes >= 0.5 * plan.coverage.bad.sum()
    assert first.position[2] == pytest.approx(5.0)
    # adding it to the layout and planning again gives the same improvement
    again = plan_site(np.vstack([LAYOUT, first.position]), CAMERA, CONFIG)
    assert again.coverage.bad.sum() == plan.coverage.bad.sum() - first.fixes


def test_prediction_agrees_with_a_monte_carlo_of_rbl_within_25_percent(plan):
    cells = sample_cells(plan, 6, np.random.default_rng(3))
    checks = check_cells(plan, cells, trials=150, seed=2)
    assert len(checks) == 6
    for c in checks:
        assert c.invalid == 0
        assert 0.75 <= c.ratio <= 1.25, c
        assert 0.75 <= c.measured_heading / c.predicted_heading <= 1.25, c


def test_too_few_beacons_and_obstacles(tmp_path):
    beacons = np.array([(0.0, 0.0, 4.0), (4.0, 0.0, 4.0), (0.0, 4.0, 4.0), (4.0, 4.0, 4.0)])
    cfg = PlanConfig(area=(-6.0, -1.0, 10.0, 5.0), grid_step=1.0, max_suggestions=0)
    free = plan_site(beacons, CAMERA, cfg)
    # a wall between x = 5 and 5.2 up to the ceiling: nothing is seen beyond it
    wall = Obstacle(np.array([5.0, -10.0, 0.0]), np.array([5.2, 10.0, 6.0]), "wall")
    walled = plan_site(beacons, CAMERA, cfg, [wall])
    east = walled.cells[:, 0] > 5.2
    assert np.all(walled.coverage.in_view[east] == 0)
    assert np.all(walled.coverage.status[east] == TOO_FEW)
    assert np.all(free.coverage.in_view[east] == 4)
    seg = blocked(np.array([[6.0, 0.0, 1.0], [1.0, 1.0, 1.0]]), beacons[:1], [wall])
    assert seg.tolist() == [[True], [False]]
    # no suggestion under an obstacle's footprint
    duct = Obstacle(np.array([-6.0, -1.0, 3.5]), np.array([-2.0, 5.0, 3.9]))
    cfg2 = PlanConfig(area=(-6.0, -1.0, 4.0, 5.0), grid_step=1.0, max_suggestions=3)
    planned = plan_site(beacons, CAMERA, cfg2, [duct])
    assert planned.suggestions
    assert all(s.position[0] > -2.0 for s in planned.suggestions)


def test_view_limit_is_the_part_of_the_lens_on_the_sensor():
    assert math.degrees(view_limit(CAMERA)) == pytest.approx(92.5, abs=0.3)
    # a circle larger than the sensor: limited by the sensor's half height (128 px of 256)
    wide = equidistant(320, 256, 185.0, image_circle_px=400)
    assert math.degrees(view_limit(wide)) == pytest.approx(92.5 * 127.5 / 200, abs=0.5)


@pytest.fixture
def files(tmp_path):
    site = {
        "beacons": [{"id": k + 1, "position": [float(v) for v in p]} for k, p in enumerate(LAYOUT)]
    }
    (tmp_path / "site.yaml").write_text(yaml.safe_dump(site))
    write_camera(CAMERA, tmp_path / "camera.yaml")
    return tmp_path


def _plan_args(d, *extra):
    return [
        "plan", "--site", str(d / "site.yaml"), "--camera-model", str(d / "camera.yaml"),
        "--area", "0,0,33,12", "--grid-step", "1", "--min-elevation-deg", "25", *extra,
    ]  # fmt: skip


def test_cli_json_plot_and_monte_carlo(files, capsys):
    rc = main(_plan_args(files, "--json", "--plot", str(files / "plan.png"), "--monte-carlo", "2",
                         "--trials", "60"))  # fmt: skip
    out = json.loads(capsys.readouterr().out)
    assert rc == 0
    assert out["coverage"]["by_reason"]["collinear"] > 0
    assert out["after_suggestions"]["bad_cells"] == 0
    assert len(out["monte_carlo"]) == 2
    assert (files / "plan.png").read_bytes()[:4] == b"\x89PNG"
    rc = main(_plan_args(files))
    text = capsys.readouterr().out
    assert rc == 0 and "suggested beacon" in text and "+1:" in text


@pytest.mark.parametrize(
    "extra, needle",
    [
        (["--area", "0,0,1"], "--area: expected X0,Y0,X1,Y1"),
        (["--area", "5,0,1,1"], "area: expected xmin < xmax"),
        (["--grid-step", "0"], "steps must be positive"),
        (["--camera-height", "6"], "expected below the ceiling"),
        (["--ceiling-obstacles", "OBST"], "obstacles[0].max: expected a corner above min"),
        (["--ceiling-obstacles", "MISSING"], "No such file"),
        (["--trials", "0"], "--trials >= 1"),
    ],
)
def test_bad_input_exits_2_with_one_line(files, capsys, extra, needle):
    (files / "obst.yaml").write_text("obstacles:\n  - {min: [0, 0, 0], max: [1, 0, 1]}\n")
    names = {"OBST": str(files / "obst.yaml"), "MISSING": str(files / "missing.yaml")}
    rc = main(_plan_args(files, *[names.get(a, a) for a in extra]))
    err = capsys.readouterr().err
    assert rc == 2
    assert err.count("\n") == 1 and needle in err and "Traceback" not in err


def test_obstacles_reader(tmp_path):
    p = tmp_path / "o.yaml"
    p.write_text("obstacles:\n  - {name: duct, min: [0, 0, 4], max: [1, 9, 4.5]}\n")
    (box,) = read_obstacles(p)
    assert box.name == "duct" and box.hi.tolist() == [1.0, 9.0, 4.5]
    for text, where in [
        ("obstacles: 3\n", ":1: obstacles: expected a list"),
        ("obstacles:\n  - {min: [0, 0], max: [1, 1, 1]}\n", ":2: obstacles[0].min: expected 3"),
        ("obstacles:\n  - {min: [0, 0, 0], max: [1, 1, 1], size: 2}\n", "obstacles[0].size"),
        ("beacons: []\n", ":1: expected a mapping with one key"),
    ]:
        p.write_text(text)
        with pytest.raises(FormatError, match=where.replace("[", r"\[").replace("]", r"\]")):
            read_obstacles(p)
