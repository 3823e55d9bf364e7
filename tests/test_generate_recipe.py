"""Dataset recipes: schema, every validation branch, expansion and seeding (no simulation here)."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from spall.dataset import expand_recipe, load_recipe, parse_recipe, record_seed
from spall_core.errors import InputFileError, RecipeError

ROOT = Path(__file__).resolve().parents[1]

BASE = """
[dataset]
name = "t"
master_seed = 7
seeds_per_cell = 2

[parameters]
width_mm = [1.0, 2.0]
snr_db = [inf, 0]
n_samples = 4096
oversample = 8
"""


def recipe(extra_params: str = "", *, dataset: str | None = None, params: str | None = None):
    ds = dataset if dataset is not None else 'name = "t"\nmaster_seed = 7\nseeds_per_cell = 2\n'
    pr = params if params is not None else "width_mm = [1.0, 2.0]\nn_samples = 4096\noversample = 8\n"
    return parse_recipe(f"[dataset]\n{ds}\n[parameters]\n{pr}{extra_params}\n")


# -- shipped recipes ---------------------------------------------------------------------------
def test_shipped_recipes_parse_with_the_documented_sizes():
    table3 = load_recipe(ROOT / "datasets" / "table3.toml")
    assert table3.axes["width_mm"].values == (0.5, 2.0, 3.5, 5.0)
    assert table3.axes["rpm"].values == (1500.0,)
    assert table3.axes["fs_hz"].values == (15360.0,)
    assert table3.axes["n_samples"].values == (8192,)
    assert math.inf in table3.axes["snr_db"].values  # with and without noise
    bench = load_recipe(ROOT / "datasets" / "benchmark.toml")
    assert bench.n_cells == 7 * 4 * 2 * 3 * 2
    assert 950 <= bench.n_records <= 1050
    smoke = load_recipe(ROOT / "datasets" / "smoke.toml")
    assert smoke.n_records <= 8


# -- expansion and seeding ---------------------------------------------------------------------
def test_expansion_order_cells_and_replicates():
    r = parse_recipe(BASE)
    specs = expand_recipe(r)
    assert r.n_cells == 4 and len(specs) == 8
    assert [s.cell for s in specs] == [0, 0, 1, 1, 2, 2, 3, 3]
    assert [s.replicate for s in specs] == [0, 1] * 4
    # grid in table order: width is the outer axis, snr the inner one
    assert [(s.params["width_mm"], s.params["snr_db"]) for s in specs[::2]] == [
        (1.0, math.inf),
        (1.0, 0.0),
        (2.0, math.inf),
        (2.0, 0.0),
    ]
    assert [s.record_id for s in specs[:2]] == ["r00000", "r00001"]
    assert specs[0].params["rpm"] == 1500.0 and specs[0].params["bearing"] == "6307"  # defaults


def test_record_seed_is_the_spawned_child_of_the_master_seed():
    specs = expand_recipe(parse_recipe(BASE))
    children = np.random.SeedSequence(7).spawn(len(specs))
    for spec, child in zip(specs, children, strict=True):
        assert spec.seed_sequence().spawn_key == child.spawn_key == (spec.index,)
        assert spec.seed == record_seed(child) == int(child.generate_state(1, np.uint64)[0])
    assert len({s.seed for s in specs}) == len(specs)


def test_random_draws_are_per_record_reproducible_and_in_range():
    r = recipe(
        "defect_position_deg = { uniform = [80, 100] }\nload_n = { loguniform = [500, 2000] }\n"
        'bearing = { choice = ["6307", "6205"] }\n'
    )
    a, b = expand_recipe(r), expand_recipe(r)
    assert [s.params for s in a] == [s.params for s in b]
    pos = [s.params["defect_position_deg"] for s in a]
    assert all(80 <= p < 100 for p in pos) and len(set(pos)) == len(pos)
    assert all(500 <= s.params["load_n"] <= 2000 for s in a)
    assert {s.params["bearing"] for s in a} <= {"6307", "6205"}
    # record i's draw does not depend on how many records the recipe has
    more = recipe(
        "defect_position_deg = { uniform = [80, 100] }\nload_n = { loguniform = [500, 2000] }\n"
        'bearing = { choice = ["6307", "6205"] }\n',
        dataset="master_seed = 7\nseeds_per_cell = 5\n",
    )
    first = expand_recipe(more)[0]
    assert first.params["defect_position_deg"] == a[0].params["defect_position_deg"]


def test_snr_none_string_and_inf_are_the_same_recipe():
    a = recipe('snr_db = "none"\n')
    b = recipe("snr_db = inf\n")
    c = recipe('snr_db = "inf"\n')
    assert a.fingerprint() == b.fingerprint() == c.fingerprint()
    assert a.axes["snr_db"].values == (math.inf,)


def test_fingerprint_ignores_name_and_description_but_not_parameters_or_format():
    a = recipe()
    b = recipe(dataset='name = "other"\ndescription = "x"\nmaster_seed = 7\nseeds_per_cell = 2\n')
    assert a.fingerprint() == b.fingerprint()
    assert a.fingerprint() != recipe("rpm = 1501\n").fingerprint()
    assert a.fingerprint() != a.fingerprint(fmt="csv")
    assert a.fingerprint() != recipe(dataset="master_seed = 8\nseeds_per_cell = 2\n").fingerprint()


def test_dry_contact_key_reaches_the_simulator_and_old_manifests_keep_their_law():
    from spall.recipe import simulate_kwargs, simulate_kwargs_from_row

    film = expand_recipe(recipe())[0]
    dry = expand_recipe(recipe("dry_contact = 1\n"))[0]
    assert simulate_kwargs(film.params, seed=1)["film_m"] is None  # the EHL film's onset
    assert simulate_kwargs(dry.params, seed=1)["film_m"] == 0.0
    # the default is left out of the fingerprint, so the older recipes keep theirs
    assert recipe().fingerprint() == recipe("dry_contact = 0\n").fingerprint()
    assert recipe().fingerprint() != recipe("dry_contact = 1\n").fingerprint()
    # a manifest row from before the key: the paper's path was dry then, the realistic path had the film
    row = {k: str(v) for k, v in film.params.items() if k != "dry_contact"}
    row["seed"] = "1"
    assert simulate_kwargs_from_row(row)["film_m"] == 0.0
    assert simulate_kwargs_from_row({**row, "realistic": "1"})["film_m"] is None
    assert simulate_kwargs_from_row({**row, "dry_contact": "0"})["film_m"] is None


def test_bearing_json_relative_to_the_recipe(tmp_path):
    (tmp_path / "b.json").write_text(
        '{"name": "mine", "n_balls": 9, "ball_diameter_mm": 7.94, "pitch_diameter_mm": 39.04}'
    )
    path = tmp_path / "r.toml"
    path.write_text(
        '[dataset]\nmaster_seed = 1\n[parameters]\nwidth_mm = 1\nbearing = "b.json"\noversample = 8\n'
    )
    r = load_recipe(path)
    assert r.bearings["b.json"].n_balls == 9
    assert r.name == "r"  # defaults to the file stem


# -- every error path --------------------------------------------------------------------------
@pytest.mark.parametrize(
    ("text", "match"),
    [
        ("[datset]\nmaster_seed = 1\n", r"datset: unknown key \(did you mean 'dataset'\?\)"),
        ("[dataset]\nmaster_seed = 1\nseed = 2\n[parameters]\nwidth_mm = 1\n", r"dataset\.seed: unknown key"),
        (
            "[dataset]\nmaster_seed = 1\n[parameters]\nwidht_mm = 1\n",
            r"parameters\.widht_mm: unknown key \(did you mean 'width_mm'\?\)",
        ),
        ("[dataset]\nmaster_seed = 1\n", r"parameters: missing"),
        ("dataset = 3\n[parameters]\nwidth_mm = 1\n", r"dataset: must be a table"),
        ("[dataset]\nmaster_seed = 1\n[parameters]\nrpm = 1500\n", r"parameters\.width_mm: missing"),
        ("[dataset]\nname = 't'\n[parameters]\nwidth_mm = 1\n", r"dataset\.master_seed: missing"),
        (
            "[dataset]\nmaster_seed = -1\n[parameters]\nwidth_mm = 1\n",
            r"master_seed = -1: must be an integer >= 0",
        ),
        (
            "[dataset]\nmaster_seed = true\n[parameters]\nwidth_mm = 1\n",
            r"master_seed = True: must be an integer",
        ),
        (
            "[dataset]\nmaster_seed = 1\nseeds_per_cell = 0\n[parameters]\nwidth_mm = 1\n",
            r"seeds_per_cell = 0: must be an integer in \[1,",
        ),
        (
            "[dataset]\nmaster_seed = 1\nformat = 'mat'\n[parameters]\nwidth_mm = 1\n",
            r"dataset\.format = 'mat': must be one of npz, csv, wav",
        ),
        (
            "[dataset]\nmaster_seed = 1\nname = ''\n[parameters]\nwidth_mm = 1\n",
            r"dataset\.name = '': must be",
        ),
        (
            "[dataset]\nmaster_seed = 1\ndescription = 3\n[parameters]\nwidth_mm = 1\n",
            r"dataset\.description = 3: must be a string",
        ),
    ],
)
def test_schema_errors(text, match):
    with pytest.raises(RecipeError, match=match):
        parse_recipe(text)


@pytest.mark.parametrize(
    ("line", "match"),
    [
        ('rpm = "fast"', r"parameters\.rpm = 'fast': must be a number in rpm"),
        ("rpm = true", r"parameters\.rpm = True: must be a number"),
        ("rpm = -1500", r"parameters\.rpm = -1500\.0 rpm: out of range, must be in \(0, 60000\]"),
        ("slip = 0.5", r"parameters\.slip = 0\.5: out of range, must be in \[0, 0\.1\]"),
        ("speed_drift = 0.5", r"parameters\.speed_drift = 0\.5: out of range, must be in \(-0\.5, 0\.5\)"),
        (
            "defect_position_deg = 360",
            r"defect_position_deg = 360\.0 deg: out of range, must be in \[0, 360\)",
        ),
        ("depth_um = 2000", r"depth_um = 2000\.0 um: out of range, must be in \(0, 1000\]"),
        ("load_n = 0", r"load_n = 0\.0 N: out of range"),
        ("snr_db = nan", r"parameters\.snr_db = nan: must be finite"),
        ("snr_db = -100", r"snr_db = -100\.0 dB: out of range, must be in \[-60, 200\]"),
        ("rpm = inf", r"parameters\.rpm = inf: must be finite"),
        ("n_samples = 8192.5", r"parameters\.n_samples = 8192\.5: must be an integer"),
        ("oversample = 0", r"parameters\.oversample = 0: out of range, must be in \[1, 1024\]"),
        ("rpm = []", r"parameters\.rpm = \[\]: a grid axis needs at least one value"),
        ("rpm = [1500, 1500]", r"parameters\.rpm = \[1500, 1500\]: grid values must be distinct"),
        ("rpm = { normal = [1500, 10] }", r"parameters\.rpm = .*exactly one of uniform, loguniform, choice"),
        ("rpm = { uniform = [1, 2], choice = [1] }", r"exactly one of"),
        ("rpm = { uniform = 1500 }", r"parameters\.rpm\.uniform = 1500: must be a non-empty list"),
        ("rpm = { uniform = [1200] }", r"parameters\.rpm\.uniform = \[1200\]: give \[low, high\]"),
        (
            "rpm = { uniform = [1800, 1200] }",
            r"parameters\.rpm\.uniform = \[1800, 1200\]: low must be < high",
        ),
        (
            "slip = { loguniform = [0, 0.01] }",
            r"parameters\.slip\.loguniform = \[0, 0\.01\]: bounds must be > 0",
        ),
        ("snr_db = { uniform = [0, inf] }", r"snr_db\.uniform = \[0, inf\]: bounds must be finite"),
        ("n_samples = { uniform = [4096, 8192] }", r"parameters\.n_samples: uniform draws need a continuous"),
        ('bearing = { uniform = ["6307", "6205"] }', r"parameters\.bearing: uniform draws need a continuous"),
        ("bearing = 6307", r"parameters\.bearing = 6307: must be a bearing name or a geometry \.json path"),
        ('bearing = "6308"', r"parameters\.bearing = '6308': unknown bearing '6308'; choose one of"),
        ('bearing = "missing.json"', r"parameters\.bearing = 'missing\.json': .*bearing file not found"),
    ],
)
def test_value_errors(line, match):
    with pytest.raises(RecipeError, match=match):
        over = "" if line.startswith("oversample") else "oversample = 8\n"
        recipe(params=f"width_mm = 1\n{over}{line}\n")


@pytest.mark.parametrize(
    ("params", "match"),
    [
        # width at least the 14 mm ball of the 6307
        ("width_mm = [2, 14]", r"parameters\.width_mm = 14: must be smaller than the ball diameter 14 mm"),
        # the 6205's ball is 7.94 mm: impossible with that bearing only
        (
            'width_mm = 8\nbearing = { choice = ["6307", "6205"] }',
            r"width_mm = 8: must be smaller than the ball diameter 7\.94 mm with bearing '6205'",
        ),
        # BPFO at 1500 rpm is 75.7 Hz: above Nyquist at 100 Hz
        (
            "width_mm = 2\nfs_hz = 100\noversample = 1024",
            r"parameters\.rpm = 1500 with fs_hz = 100: the fault frequency BPFO = 75\.7 Hz "
            r".*above the Nyquist",
        ),
        # 3 fault periods of 13.2 ms need 610 samples at 15,360 Hz; 256 samples last 16.7 ms
        (
            "width_mm = 2\nn_samples = 256",
            r"parameters\.n_samples = 256 at fs_hz = 15360: .*fewer than 3 fault periods.*n_samples >= 610",
        ),
        (
            "width_mm = 2\noversample = 4",
            r"parameters\.oversample = 4 with fs_hz = 15360: the internal rate 61440 Hz cannot be reached "
            r".*oversample >= 7",
        ),
        (
            "width_mm = 2\nfs_hz = 100000\noversample = 256",
            r"parameters\.oversample = 256 with fs_hz = 100000: .* above the model's limit",
        ),
        (
            "width_mm = 2\nresonance_hz = 60000",
            r"parameters\.resonance_hz = 60000: the internal rate 122880 Hz .*cannot integrate it stably",
        ),
        ("width_mm = 2\nn_samples = 10000000", r"n_samples × oversample = 80000000: more than"),
        ("width_mm = 2\nfs_hz = 15360.5", None),  # fine for npz (checked below for wav)
    ],
)
def test_impossible_combinations(params, match):
    text = f"[dataset]\nmaster_seed = 1\n[parameters]\noversample = 8\n{params}\n".replace(
        "oversample = 8\n", "" if "oversample" in params else "oversample = 8\n"
    )
    if match is None:
        parse_recipe(text)
        return
    with pytest.raises(RecipeError, match=match):
        parse_recipe(text)


def test_wav_needs_an_integer_rate():
    with pytest.raises(RecipeError, match=r"fs_hz = 15360\.5: WAV stores an integer rate"):
        parse_recipe(
            "[dataset]\nmaster_seed = 1\nformat = 'wav'\n[parameters]\nwidth_mm = 2\nfs_hz = 15360.5\n"
            "oversample = 8\n"
        )


def test_too_many_records():
    widths = ", ".join(str(0.001 * i) for i in range(1, 1001))
    with pytest.raises(RecipeError, match=r"1000 cells × seeds_per_cell 1001 = 1001000 records exceeds"):
        parse_recipe(
            f"[dataset]\nmaster_seed = 1\nseeds_per_cell = 1001\n[parameters]\nwidth_mm = [{widths}]\n"
            "oversample = 8\n"
        )


def test_file_errors(tmp_path):
    with pytest.raises(InputFileError, match=r"nope\.toml: recipe file not found"):
        load_recipe(tmp_path / "nope.toml")
    bad = tmp_path / "bad.toml"
    bad.write_text("[dataset\nmaster_seed = 1\n")
    with pytest.raises(InputFileError, match=r"bad\.toml: not valid TOML"):
        load_recipe(bad)
