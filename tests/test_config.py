"""YAML configs: the shipped files equal the dataclass defaults, units convert, bad input is refused."""

from __future__ import annotations

import dataclasses
import math
import re
from pathlib import Path

import numpy as np
import pytest

from cvpst_gym import config
from cvpst_gym.physics import cvpst as cv
from cvpst_gym.physics import engine as eng
from cvpst_gym.physics import gearbox as gb
from cvpst_gym.physics import vehicle as veh
from cvpst_gym.powertrain import Powertrain
from cvpst_gym.units import RAD_S_PER_RPM

REPO = Path(__file__).resolve().parent.parent
CONFIGS = REPO / "cvpst_gym" / "configs"

COMPONENTS = [
    ("vehicle.yml", config.load_vehicle, veh.VehicleParams),
    ("engine.yml", config.load_engine, eng.EngineParams),
    ("cvpst.yml", config.load_cvpst, cv.CVPSTParams),
    ("five_speed.yml", config.load_gearbox, gb.StepGearboxParams),
]


def write(path: Path, text: str) -> Path:
    path.write_text(text, encoding="utf-8")
    return path


# ---------------------------------------------------------------------------------------------
# The shipped files
# ---------------------------------------------------------------------------------------------


def test_configs_dir_is_the_package_folder_whatever_the_cwd(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert config.configs_dir() == CONFIGS
    assert (config.configs_dir() / "thesis_vehicle.yml").is_file()


def test_each_config_has_one_copy_in_the_package():
    """Package data only: a top-level configs/ would not be installed, and would drift from it."""
    assert not (REPO / "configs").exists()
    assert not list((REPO / "cvpst_gym" / "data").glob("*.yml"))
    assert config.shipped_configs() == sorted(p.name for p in CONFIGS.glob("*.yml"))
    assert {"ppo.yml", "ppo_scratch.yml", "thesis_vehicle.yml", "engine.yml"} <= set(config.shipped_configs())


@pytest.mark.parametrize("name", ["ppo.yml", "ppo", "configs/ppo.yml", Path("configs/ppo.yml")])
def test_shipped_config_by_name_or_former_path(name, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert config.shipped_config(name) == CONFIGS / "ppo.yml"


@pytest.mark.parametrize("name", ["nope.yml", "other/ppo.yml", "configs/x/ppo.yml", "/configs/ppo.yml", ""])
def test_shipped_config_is_none_for_other_names(name):
    assert config.shipped_config(name) is None


@pytest.mark.parametrize(("name", "loader", "cls"), COMPONENTS, ids=[c[0] for c in COMPONENTS])
def test_component_file_equals_dataclass_defaults_field_by_field(name, loader, cls):
    loaded = loader(CONFIGS / name)
    default = cls()
    for f in dataclasses.fields(cls):
        assert getattr(loaded, f.name) == getattr(default, f.name), f"{name}: {f.name}"
    assert loaded == default


@pytest.mark.parametrize(("name", "loader", "cls"), COMPONENTS, ids=[c[0] for c in COMPONENTS])
def test_component_file_sets_every_field(name, loader, cls):
    """Every field is written out (with its source comment), not left to the default."""
    data = config.read_yaml(CONFIGS / name)
    written = set()
    for key in data:
        for field in (f.name for f in dataclasses.fields(cls)):
            if key == field or key.startswith(field + "_"):
                written.add(field)
    written |= {"fuel_map"} if "fuel_map_csv" in data else set()
    assert written == {f.name for f in dataclasses.fields(cls)}


PHYSICS_CONFIGS = ("vehicle.yml", "engine.yml", "cvpst.yml", "cvpst_table63.yml", "five_speed.yml",
                   "thesis_vehicle.yml")  # fmt: skip


def test_every_value_line_has_a_source_comment():
    """Every physical value says where it comes from (training configs such as ppo.yml are not physics)."""
    for path in (CONFIGS / name for name in PHYSICS_CONFIGS):
        for line in path.read_text(encoding="utf-8").splitlines():
            if line.strip() and not line.lstrip().startswith("#") and ":" in line:
                assert "#" in line, f"{path.name}: no source comment on {line!r}"


def test_composed_file_equals_powertrain_defaults():
    pt = config.load_powertrain()
    assert pt == Powertrain()
    assert config.load_powertrain(CONFIGS / "thesis_vehicle.yml") == Powertrain()


def test_transmission_and_launch_overrides():
    pt = config.load_powertrain(transmission="step", launch="rigid")
    assert (pt.transmission, pt.launch) == ("step", "rigid")
    with pytest.raises(ValueError, match=r"transmission must be one of 'cvpst', 'step', got 'cvt'"):
        config.load_powertrain(transmission="cvt")


def test_table63_gear_set_and_continuity():
    p = config.load_cvpst(CONFIGS / "cvpst_table63.yml")
    assert p.rg == pytest.approx(28 / 100, abs=1e-12)
    assert p.rcg == pytest.approx(32 / 56, abs=1e-6)
    assert p.step_up_ratios[0] == pytest.approx(28 / 18, abs=1e-6)
    rt_max = cv.cvpst_ratio(2.5, p.rg, p.rcg)
    rt_min = cv.cvpst_ratio(0.5, p.rg, p.rcg)
    need = p.step_up_ratios[0] * rt_min / rt_max
    assert need == pytest.approx(0.5560, abs=5e-5)
    assert need <= p.step_up_ratios[1] <= need + 1e-5  # raised to continuity, no further
    # table 6-3's own 0.484 breaks continuity (eq. 4-31) and is refused
    with pytest.raises(
        ValueError, match=r"cvpst\.step_up_ratios must meet step-up continuity.*got rst2=0\.484"
    ):
        config.validate(dataclasses.replace(p, step_up_ratios=(p.step_up_ratios[0], 0.484)))


def test_composed_variant_with_from_override_and_section_file(tmp_path):
    f = write(
        tmp_path / "variant.yml",
        f"vehicle: {{from: {CONFIGS / 'vehicle.yml'}, mass: 900}}\n"
        f"cvpst: {CONFIGS / 'cvpst_table63.yml'}\n"
        "transmission: step\nlaunch_speed_rpm: 1200\n",
    )
    pt = config.load_powertrain(f)
    assert pt.vehicle == dataclasses.replace(veh.VehicleParams(), mass=900.0)
    assert pt.cvpst.rg == 0.28
    assert pt.engine == eng.EngineParams()
    assert pt.transmission == "step"
    assert pt.launch_speed == 1200 * RAD_S_PER_RPM


def test_dict_source_resolves_files_in_configs_dir(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    pt = config.load_powertrain(
        {"cvpst": "cvpst_table63.yml", "gearbox": {"ratios": [3.0, 1.0], "efficiencies": [0.9, 1]}}
    )
    assert pt.cvpst.rcg == 0.571429
    assert pt.gearbox == gb.StepGearboxParams((3.0, 1.0), (0.9, 1.0))


# ---------------------------------------------------------------------------------------------
# Units at the edge
# ---------------------------------------------------------------------------------------------


def test_unit_suffixes_convert_to_si():
    v = config.load_vehicle({"wind_speed_kmh": 36, "final_drive_efficiency_percent": 95})
    assert v.wind_speed == pytest.approx(10.0, rel=1e-15)
    assert v.final_drive_efficiency == pytest.approx(0.95, rel=1e-15)
    e = config.load_engine({"idle_speed_rpm": 1200, "max_speed": 400.0, "willans_best_speed_rpm": 2000})
    assert e.idle_speed == pytest.approx(1200 * 2 * math.pi / 60, rel=1e-15)
    assert e.max_speed == 400.0
    assert e.willans_best_speed == pytest.approx(2000 * 2 * math.pi / 60, rel=1e-15)
    g = config.load_gearbox({"ratios": [3, 2, 1], "efficiencies_percent": [97, 98, 100]})
    assert g.ratios == (3.0, 2.0, 1.0)
    assert g.efficiencies == pytest.approx((0.97, 0.98, 1.0), rel=1e-15)
    assert isinstance(g.ratios, tuple) and isinstance(g.efficiencies, tuple)


def test_exact_field_names_win_over_suffixes():
    v = config.load_vehicle({"grade_percent": 5})  # a field, not "grade" + _percent
    assert v.grade_percent == 5.0
    e = config.load_engine({"torque_coefficients_rpm": [0, 0, 100]})  # a field, not converted
    assert e.torque_coefficients_rpm == (0.0, 0.0, 100.0)


@pytest.mark.parametrize(
    ("data", "message"),
    [
        ({"mass_kmh": 3}, r"vehicle\.mass_kmh: the suffix _kmh applies only to vehicle speeds, not to mass"),
        ({"wind_speed_rpm": 3}, r"vehicle\.wind_speed_rpm: the suffix _rpm applies only to engine speeds"),
        ({"wind_speed": 1.0, "wind_speed_kmh": 3.6}, r"vehicle\.wind_speed is given twice"),
    ],
)
def test_misused_suffix_is_refused(data, message):
    with pytest.raises(ValueError, match=message):
        config.load_vehicle(data)


def test_percent_rule_is_stated_in_percent():
    with pytest.raises(
        ValueError, match=r"vehicle\.final_drive_efficiency_percent must be in \(0, 100\], got 120"
    ):
        config.load_vehicle({"final_drive_efficiency_percent": 120})


def test_torque_table_in_rpm():
    e = config.load_engine({"torque_table": {"rpm": [1000, 2000, 3500], "torque_nm": [120, 150, 140]}})
    ws, ts = e.torque_table
    assert ws == pytest.approx((1000 * RAD_S_PER_RPM, 2000 * RAD_S_PER_RPM, 3500 * RAD_S_PER_RPM), rel=1e-15)
    assert ts == (120.0, 150.0, 140.0)
    assert eng.wot_torque(1500 * RAD_S_PER_RPM, e) == pytest.approx(135.0, rel=1e-12)
    with pytest.raises(ValueError, match=r"engine\.torque_table speeds must be >= 0 and strictly increasing"):
        config.load_engine({"torque_table": {"rpm": [1000, 900], "torque_nm": [120, 150]}})
    with pytest.raises(ValueError, match=r"engine\.torque_table needs exactly one of rpm/speed"):
        config.load_engine({"torque_table": {"rpm": [1000, 2000], "speed": [1, 2], "torque_nm": [1, 2]}})


# ---------------------------------------------------------------------------------------------
# Fuel map CSV
# ---------------------------------------------------------------------------------------------

CSV = """# fuel rate g/s; rows rpm, columns brake torque N·m
rpm,0,50,100,150
1000,0.20,0.55,0.95,1.40
2000,0.40,1.00,1.75,2.60
3000,0.70,1.60,2.70,3.90
3500,0.90,2.00,3.30,4.80
"""


def test_fuel_map_csv_relative_to_yaml_and_exact_at_grid_points(tmp_path, monkeypatch):
    sub = tmp_path / "maps"
    sub.mkdir()
    write(sub / "map.csv", CSV)
    f = write(sub / "engine.yml", "fuel_map_csv: map.csv\n")
    monkeypatch.chdir(tmp_path)  # the CSV is found next to the YAML, not in the cwd
    e = config.load_engine(f)
    table = e.fuel_map
    assert isinstance(table, eng.FuelMapTable)
    assert table.torques == (0.0, 50.0, 100.0, 150.0)
    assert table.speeds == pytest.approx(
        tuple(n * RAD_S_PER_RPM for n in (1000, 2000, 3000, 3500)), rel=1e-15
    )
    rows = [line.split(",") for line in CSV.splitlines()[2:]]
    for i, row in enumerate(rows):
        for j, cell in enumerate(row[1:]):
            assert table(table.speeds[i], table.torques[j]) == float(cell) / 1000.0
    # midway between grid points: bilinear
    mid = table(1500 * RAD_S_PER_RPM, 75.0)
    assert mid == pytest.approx((0.55 + 0.95 + 1.00 + 1.75) / 4 / 1000, rel=1e-12)
    # the engine's fuel rate uses it (mid speed: no idle floor, no cut)
    assert eng.fuel_rate(table.speeds[1], 100.0, None, e) == pytest.approx(1.75e-3, rel=1e-15)


def test_fuel_map_csv_missing_or_bad(tmp_path):
    f = write(tmp_path / "engine.yml", "fuel_map_csv: nowhere.csv\n")
    with pytest.raises(ValueError, match=r"engine\.yml: engine\.fuel_map_csv: no such file .*nowhere\.csv"):
        config.load_engine(f)
    write(tmp_path / "bad.csv", "rpm,0,50\n1000,0.2,0.5\n900,0.3,0.6\n")
    f = write(tmp_path / "engine2.yml", "fuel_map_csv: bad.csv\n")
    with pytest.raises(ValueError, match=r"bad\.csv: speeds must be strictly increasing"):
        config.load_engine(f)


# ---------------------------------------------------------------------------------------------
# Validation: file, field, value and rule in the message; nothing half-loaded
# ---------------------------------------------------------------------------------------------


def test_bad_value_message_names_file_field_value_and_rule(tmp_path):
    f = write(tmp_path / "vehicle.yml", "mass: -5\n")
    with pytest.raises(ValueError) as err:
        config.load_vehicle(f)
    assert str(err.value) == f"{f}: vehicle.mass must be > 0, got -5"


def test_unknown_key_names_file_and_key(tmp_path):
    f = write(tmp_path / "vehicle.yml", "mass: 800\nmas: 3\n")
    with pytest.raises(
        ValueError, match=rf"^{re.escape(str(f))}: unknown key vehicle\.mas \(did you mean mass\?\)"
    ):
        config.load_vehicle(f)
    f = write(tmp_path / "pt.yml", f"vehicle: {CONFIGS / 'vehicle.yml'}\nspeed_limit: 3\n")
    with pytest.raises(ValueError, match=r"pt\.yml: unknown key speed_limit"):
        config.load_powertrain(f)


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("mass: .nan\n", r"vehicle\.mass must be finite, got nan"),
        ("mass: .inf\n", r"vehicle\.mass must be finite, got inf"),
        ("wind_speed_kmh: -.inf\n", r"vehicle\.wind_speed_kmh must be finite, got -inf"),
        ("mass: heavy\n", r"vehicle\.mass must be a number, got 'heavy' \(str\)"),
        ("mass: true\n", r"vehicle\.mass must be a number, got True \(bool\)"),
        ("mass: 1e3\n", r"vehicle\.mass must be a number, got '1e3' \(str\) \(PyYAML reads exponent"),
        ("mass: [800]\n", r"vehicle\.mass must be a number, got \[800\] \(list\)"),
        (
            "rolling_model: 3\n",
            r"vehicle\.rolling_model must be one of 'constant', 'linear', 'pressure', got 3",
        ),
        ("rolling_model: quadratic\n", r"vehicle\.rolling_model must be one of .*got 'quadratic'"),
        ("inertia_model: gillespie\n", r"vehicle\.inertia_model must be one of 'mass_factor', 'inertias'"),
        ("wheel_radius: 0\n", r"vehicle\.wheel_radius must be > 0, got 0"),
        ("final_drive_efficiency: 1.2\n", r"vehicle\.final_drive_efficiency must be in \(0, 1\], got 1\.2"),
        ("final_drive_efficiency: 0\n", r"vehicle\.final_drive_efficiency must be in \(0, 1\], got 0"),
        ("air_density: -1.2\n", r"vehicle\.air_density must be > 0, got -1\.2"),
        ("air_temperature: -300\n", r"vehicle\.air_temperature must be > -273\.16, got -300"),
    ],
)
def test_vehicle_rules(tmp_path, text, message):
    f = write(tmp_path / "vehicle.yml", text)
    with pytest.raises(ValueError, match=rf"^{re.escape(str(f))}: {message}"):
        config.load_vehicle(f)


@pytest.mark.parametrize(
    ("data", "message"),
    [
        (
            {"idle_speed_rpm": 3600},
            r"engine\.idle_speed_rpm must be below engine\.max_speed, got engine\.idle_speed_rpm=3600",
        ),
        ({"max_speed_rpm": 900}, r"engine\.idle_speed must be below engine\.max_speed_rpm"),
        ({"torque_coefficients_rpm": [1, 2]}, r"engine\.torque_coefficients_rpm must have 3 numbers, got 2"),
        (
            {"torque_coefficients_rpm": [0, -1, 100]},
            r"engine\.torque_coefficients_rpm must give a positive WOT",
        ),
        (
            {"willans_efficiency_percent": 120},
            r"engine\.willans_efficiency_percent must be in \(0, 100\], got 120",
        ),
        ({"enrichment_onset": 1.0}, r"engine\.enrichment_onset must be in \(0, 1\), got 1"),
        ({"fmep_coefficients_kpa": [97, -15, 5]}, r"engine\.fmep_coefficients_kpa must all be >= 0"),
        (
            {"willans_speed_drop": 0.9, "willans_best_speed_rpm": 1000},
            r"engine\.willans_speed_drop with .* makes the Willans efficiency <= 0",
        ),
        ({"displacement": 0}, r"engine\.displacement must be > 0"),
    ],
)
def test_engine_rules(data, message):
    with pytest.raises(ValueError, match=rf"^config: {message}"):
        config.load_engine(data)


@pytest.mark.parametrize(
    ("data", "message"),
    [
        ({"rc_min": 2.5}, r"cvpst\.rc_max must exceed cvpst\.rc_min, got rc_max=2\.5, rc_min=2\.5"),
        ({"rc_min": 0}, r"cvpst\.rc_min must be > 0, got 0"),
        ({"rg": -0.2}, r"cvpst\.rg must be > 0, got -0\.2"),
        ({"step_up_ratios": [0.46, 1.55]}, r"cvpst\.step_up_ratios must be decreasing"),
        ({"step_up_ratios": [1.55]}, r"cvpst\.step_up_ratios must have 2 numbers, got 1"),
        ({"step_up_efficiency": 1.01}, r"cvpst\.step_up_efficiency must be in \(0, 1\]"),
        ({"efficiency_outside": "hold"}, r"cvpst\.efficiency_outside must be one of 'extrapolate', 'clamp'"),
        (
            {"efficiency_high": [-40, 7.9, 89.5]},
            r"cvpst\.efficiency_low/cvpst\.efficiency_high must give an efficiency in \(5, 100\) %",
        ),
    ],
)
def test_cvpst_rules(data, message):
    with pytest.raises(ValueError, match=rf"^config: {message}"):
        config.load_cvpst(data)


@pytest.mark.parametrize(
    ("data", "message"),
    [
        ({"ratios": [1, 2], "efficiencies": [1, 1]}, r"gearbox\.ratios must be strictly decreasing"),
        ({"ratios": [2, 2], "efficiencies": [1, 1]}, r"gearbox\.ratios must be strictly decreasing"),
        ({"ratios": [2, -1], "efficiencies": [1, 1]}, r"gearbox\.ratios must all be > 0, got \[2, -1\]"),
        ({"ratios": [2, 1]}, r"gearbox\.efficiencies must have one value per gear \(2\), got 5"),
        ({"ratios": []}, r"gearbox\.ratios must not be empty"),
        ({"ratios": "3.875"}, r"gearbox\.ratios must be a list of numbers, got '3\.875'"),
        ({"ratios": [2, 1], "efficiencies": [0.9, 1.1]}, r"gearbox\.efficiencies must all be in \(0, 1\]"),
    ],
)
def test_gearbox_rules(data, message):
    with pytest.raises(ValueError, match=rf"^config: {message}"):
        config.load_gearbox(data)


def test_powertrain_rules():
    with pytest.raises(ValueError, match=r"^config: launch must be one of 'clutch', 'rigid', got 'slip'"):
        config.load_powertrain({"launch": "slip"})
    with pytest.raises(
        ValueError, match=r"^config: launch_speed_rpm must be below engine\.max_speed .*got 4000"
    ):
        config.load_powertrain({"launch_speed_rpm": 4000})
    with pytest.raises(ValueError, match=r"^config: vehicle must be a file name or a mapping"):
        config.load_powertrain({"vehicle": 3})


def test_error_in_referenced_file_names_that_file(tmp_path):
    write(tmp_path / "car.yml", "mass: 0\n")
    f = write(tmp_path / "pt.yml", "vehicle: car.yml\n")
    with pytest.raises(ValueError) as err:
        config.load_powertrain(f)
    assert str(err.value) == f"{tmp_path / 'car.yml'}: vehicle.mass must be > 0, got 0"
    f = write(tmp_path / "pt2.yml", "vehicle: missing.yml\n")
    with pytest.raises(ValueError, match=r"missing\.yml: no such file"):
        config.load_powertrain(f)


def test_bad_yaml_and_non_mapping(tmp_path):
    with pytest.raises(ValueError, match=r"not valid YAML"):
        config.load_vehicle(write(tmp_path / "a.yml", "mass: [800\n"))
    with pytest.raises(ValueError, match=r"b\.yml: must hold a mapping"):
        config.load_vehicle(write(tmp_path / "b.yml", "- 800\n"))
    with pytest.raises(ValueError, match=r"nope\.yml: no such file"):
        config.load_vehicle(tmp_path / "nope.yml")


def test_validate_applies_the_same_rules_to_params_built_in_code():
    for default in (
        veh.VehicleParams(),
        eng.EngineParams(),
        cv.CVPSTParams(),
        gb.StepGearboxParams(),
        Powertrain(),
    ):
        assert config.validate(default) is default
    with pytest.raises(ValueError) as err:
        dataclasses.replace(veh.VehicleParams(), mass=-5.0)
    assert str(err.value) == "vehicle.mass must be > 0, got -5"
    nan_mass = veh.VehicleParams()
    object.__setattr__(nan_mass, "mass", float("nan"))  # altered behind the dataclass's back
    with pytest.raises(ValueError, match=r"^env kwargs: vehicle\.mass must be finite, got nan"):
        config.validate(Powertrain(vehicle=nan_mass), where="env kwargs")
    with pytest.raises(ValueError, match=r"engine\.idle_speed must be below engine\.max_speed, got "
                       r"engine\.idle_speed=400 rad/s \(3819\.72 rpm\)"):  # fmt: skip
        Powertrain(engine=dataclasses.replace(eng.EngineParams(), idle_speed=400.0))
    with pytest.raises(ValueError, match=r"cvpst\.rc_max must exceed"):
        Powertrain(cvpst=cv.CVPSTParams(rc_max=0.4))
    with pytest.raises(ValueError, match=r"gearbox\.ratios must all be > 0"):
        gb.StepGearboxParams(ratios=(np.float64(2.0), -1.0), efficiencies=(1.0, 1.0))
    # numpy numbers and lists (an env's JSON kwargs) are numbers and sequences too
    assert config.validate(gb.StepGearboxParams(ratios=[np.float64(2.0), 1], efficiencies=[1.0, 0.9]))
    with pytest.raises(TypeError):
        config.validate(object())


def test_env_params_refuse_a_negative_mass_as_the_yaml_path_does():
    """Issue 10 item 9: the dataclass path and the YAML path share one rule and one message."""
    from cvpst_gym.envs.params import EnvParams

    with pytest.raises(ValueError) as from_code:
        EnvParams(powertrain=Powertrain(veh.VehicleParams(mass=-5)))
    with pytest.raises(ValueError) as from_yaml:
        config.load_powertrain({"vehicle": {"mass": -5}})
    assert str(from_code.value) == "vehicle.mass must be > 0, got -5"
    assert str(from_yaml.value) == f"config: {from_code.value}"


def test_cvpst_refuses_rc_max_below_rc_min_naming_both_fields():
    with pytest.raises(ValueError) as err:
        cv.CVPSTParams(rc_max=0.4, rc_min=0.5)
    assert str(err.value) == "cvpst.rc_max must exceed cvpst.rc_min, got rc_max=0.4, rc_min=0.5"
    with pytest.raises(ValueError) as from_yaml:
        config.load_cvpst({"rc_max": 0.4, "rc_min": 0.5})
    assert str(from_yaml.value) == f"config: {err.value}"


def test_every_dataclass_path_rule_matches_the_yaml_path():
    """Field by field, a bad value built in code gets the message the YAML loader gives (SI keys)."""
    bad = {"mass": 0, "payload": -1, "tyre_friction": 0, "front_weight_share": 1.5, "cg_height_ratio": -0.1}
    for field, value in bad.items():
        with pytest.raises(ValueError) as from_code:
            veh.VehicleParams(**{field: value})
        with pytest.raises(ValueError) as from_yaml:
            config.load_vehicle({field: value})
        assert str(from_yaml.value) == f"config: {from_code.value}", field
    with pytest.raises(ValueError, match=r"^engine\.accessory_power must be >= 0, got -1$"):
        eng.EngineParams(accessory_power=-1)


PARAMETER_CLASSES = [veh.VehicleParams, eng.EngineParams, cv.CVPSTParams, gb.StepGearboxParams, Powertrain]


@pytest.mark.parametrize("cls", [*PARAMETER_CLASSES, "EnvParams"], ids=lambda c: getattr(c, "__name__", c))
def test_every_dataclass_field_declares_its_rule(cls):
    """A field cannot be added unvalidated: each one carries a rule in its metadata."""
    from cvpst_gym import rules
    from cvpst_gym.envs.params import EnvParams

    cls = EnvParams if cls == "EnvParams" else cls
    missing = [f.name for f in dataclasses.fields(cls) if f.init and rules.declared_rule(f) is None]
    assert not missing, f"{cls.__name__} fields without a rule: {missing}"


def test_yaml_sections_are_the_powertrain_components():
    assert config._COMPONENTS == {
        "vehicle": veh.VehicleParams,
        "engine": eng.EngineParams,
        "cvpst": cv.CVPSTParams,
        "gearbox": gb.StepGearboxParams,
    }
    for name, cls in config._COMPONENTS.items():  # each class words its fields in its own section
        first = next(f for f in dataclasses.fields(cls) if rules_kind(f) in ("float", "floats"))
        with pytest.raises(ValueError, match=rf"^{name}\.{first.name} must"):
            cls(**{first.name: "x"})


def rules_kind(f: dataclasses.Field) -> str:
    from cvpst_gym import rules

    rule = rules.declared_rule(f)
    return rule.kind if rule else ""


def test_failed_load_leaves_nothing_behind(tmp_path):
    """A bad file raises; the loader returns no partially-built object and caches nothing."""
    good = config.load_vehicle(CONFIGS / "vehicle.yml")
    f = write(tmp_path / "v.yml", "mass: 900\nwheel_radius: -1\n")
    with pytest.raises(ValueError):
        config.load_vehicle(f)
    assert config.load_vehicle(CONFIGS / "vehicle.yml") == good == veh.VehicleParams()


def test_config_has_no_rule_table_of_its_own():
    """The rules live in the dataclasses' field metadata only (issue 10 item 9)."""
    assert not hasattr(config, "_RULES")
