"""Config system and vehicle parameter files: every ConfigError case names file, key, value, expectation."""

from __future__ import annotations

import subprocess
import sys
import textwrap
from pathlib import Path

import pytest
import yaml

from overtake_env.config import CONFIG_DIR, ConfigError, apply_overrides, parse_overrides
from overtake_env.vehicle import VehicleParams, derive_dstp_tyre, load_vehicle

VEHICLE_TABLE_KEYS = [
    "mass", "yaw_inertia", "cg_to_front", "cg_to_rear", "track_front", "track_rear", "cg_height",
    "roll_inertia", "roll_centre_front", "roll_centre_rear", "roll_stiffness_front",
    "roll_stiffness_rear", "roll_damping_front", "roll_damping_rear", "wheel_radius", "wheel_inertia",
    "tyre_radial_stiffness", "road_friction", "drag_area", "air_density", "aero_centre_height",
    "rolling_f0", "rolling_f2", "relaxation_long", "relaxation_lat", "motor_max_torque",
    "motor_max_power", "gear_ratio", "driveline_efficiency", "brake_max_torque", "brake_balance_front",
    "max_steer", "max_steer_rate", "pacejka_a", "pacejka_b", "dstp_p2", "dstp_p4", "dstp_p3_front",
    "dstp_p3_rear", "dstp_mu_front", "dstp_mu_rear",
]


@pytest.fixture()
def vehicle_file(tmp_path: Path):
    """Write a copy of compact_ev.yaml with some keys changed; returns its path."""

    def write(**changes):
        data = yaml.safe_load((CONFIG_DIR / "vehicles" / "compact_ev.yaml").read_text())
        for key, value in changes.items():
            if value is None:
                data.pop(key)
            else:
                data[key] = value
        path = tmp_path / "car.yaml"
        path.write_text(yaml.safe_dump(data))
        return path

    return write


def _raises(path, key: str, value_text: str, expected_text: str) -> ConfigError:
    with pytest.raises(ConfigError) as info:
        load_vehicle(path)
    msg = str(info.value)
    assert str(path) in msg, msg
    assert key in msg, msg
    assert value_text in msg, msg
    assert expected_text in msg, msg
    assert info.value.key is not None and info.value.key.startswith(key)
    return info.value


def test_shipped_vehicles_load_and_expose_every_table_key():
    for name in ("compact_ev", "commonroad_ford_escort", "compact_ev_published_tyre"):
        params = load_vehicle(name)
        for key in VEHICLE_TABLE_KEYS:
            value = getattr(params, key)
            assert value is not None, (name, key)
    ford = load_vehicle("commonroad_ford_escort")
    assert ford.mass == pytest.approx(1225.887) and ford.cg_to_front == pytest.approx(0.88392)


def test_dstp_keys_derived_from_pacejka_when_absent():
    params = load_vehicle("compact_ev")
    derived = derive_dstp_tyre(params.pacejka_a, params.mass, params.cg_to_front, params.cg_to_rear)
    for key, value in derived.items():
        assert getattr(params, key) == pytest.approx(value)
    # Front wheel load 4.414 kN: D = (-55 Fz + 1750) Fz -> mu_f = 1.507; BCD/(C D) in 1/deg * 180/pi.
    Fz = 1500 * 9.81 * 1.56 / 2.6 / 2 / 1000
    D = (-55 * Fz + 1750) * Fz
    B = 1900 * __import__("math").sin(2 * __import__("math").atan(Fz / 7.2)) / (1.55 * D)
    assert params.dstp_mu_front == pytest.approx(D / (Fz * 1000))
    assert params.dstp_p3_front == pytest.approx(B * 180 / 3.141592653589793)
    assert params.dstp_p2 == 1.55


def test_dstp_keys_given_in_file_are_kept(vehicle_file):
    params = load_vehicle(vehicle_file(dstp_p3_front=12.0, dstp_mu_front=1.2))
    assert params.dstp_p3_front == 12.0 and params.dstp_mu_front == 1.2
    assert params.dstp_p3_rear == pytest.approx(load_vehicle("compact_ev").dstp_p3_rear)


def test_unknown_key(vehicle_file):
    err = _raises(vehicle_file(masss=1500.0), "masss", "1500", "one of")
    assert "did you mean 'mass'" in str(err)


def test_wrong_type(vehicle_file):
    _raises(vehicle_file(mass="heavy"), "mass", "'heavy'", "a number")
    _raises(vehicle_file(mass=True), "mass", "True", "a number")


def test_negative_mass(vehicle_file):
    _raises(vehicle_file(mass=-1500.0), "mass", "-1500.0", "[100.0, 60000.0] kg")


def test_wheelbase_not_positive(vehicle_file):
    _raises(vehicle_file(cg_to_front=0.0, cg_to_rear=0.0), "cg_to_front", "0.0", "a + b > 0")
    _raises(vehicle_file(cg_to_rear=-1.0), "cg_to_rear", "-1.0", "[0.0, 10.0]")


def test_friction_not_positive(vehicle_file):
    _raises(vehicle_file(road_friction=0.0), "road_friction", "0.0", "[0.05, 2.0]")
    _raises(vehicle_file(road_friction=-0.3), "road_friction", "-0.3", "[0.05, 2.0]")


def test_pacejka_wrong_length(vehicle_file):
    _raises(vehicle_file(pacejka_a=[1.5, 2.0, 3.0]), "pacejka_a", "[1.5, 2.0, 3.0]", "exactly 14")
    _raises(vehicle_file(pacejka_b=[1.0] * 12), "pacejka_b", "[1.0", "exactly 11")
    _raises(vehicle_file(pacejka_b=[1.65, "x"] + [0.0] * 9), "pacejka_b[1]", "'x'", "a number")


def test_missing_required_key(vehicle_file):
    _raises(vehicle_file(mass=None), "mass", "None", "a number")


def test_physically_impossible_values(vehicle_file):
    _raises(vehicle_file(roll_centre_front=0.6), "roll_centre_front", "0.6", "< cg_height")
    _raises(vehicle_file(pacejka_a=[1.55, -55.0, -1750.0] + [0.0] * 11), "pacejka_a", "-1750",
            "(a1 F_z + a2) F_z > 0")
    _raises(vehicle_file(driveline_efficiency=1.3), "driveline_efficiency", "1.3", "(0.0, 1.0]")


def test_bad_files(tmp_path: Path):
    with pytest.raises(ConfigError, match="no such config file"):
        load_vehicle(tmp_path / "nope.yaml")
    bad = tmp_path / "bad.yaml"
    bad.write_text("mass: [1, 2\n")
    with pytest.raises(ConfigError, match="invalid YAML"):
        load_vehicle(bad)
    bad.write_text("- 1\n- 2\n")
    with pytest.raises(ConfigError, match="mapping"):
        load_vehicle(bad)
    with pytest.raises(ConfigError, match="compact_ev"):
        load_vehicle("no_such_vehicle")


def test_overrides_from_python_and_command_line():
    assert load_vehicle("compact_ev", {"mass": 1600}).mass == 1600.0
    assert load_vehicle("compact_ev", ["mass=1700", "road_friction=0.5"]).road_friction == 0.5
    assert parse_overrides(["reward.K_overtake=2", "a.b.c=true", "name=car", "xs=[1, 2]"]) == {
        "reward": {"K_overtake": 2}, "a": {"b": {"c": True}}, "name": "car", "xs": [1, 2]}
    merged = apply_overrides({"reward": {"K_overtake": 1, "K_goback": 1}}, {"reward.K_goback": 3})
    assert merged == {"reward": {"K_overtake": 1, "K_goback": 3}}
    with pytest.raises(ConfigError, match=r"key\.sub=value"):
        parse_overrides(["no_equals_sign"])
    with pytest.raises(ConfigError, match="mass"):
        load_vehicle("compact_ev", ["mass=-1"])


def test_params_are_frozen_and_replace_validates():
    params = load_vehicle("compact_ev")
    with pytest.raises(AttributeError):
        params.mass = 10.0  # type: ignore[misc]
    heavier = params.replace(mass=1800.0)
    assert heavier.mass == 1800.0 and heavier.dstp_mu_front != params.dstp_mu_front
    with pytest.raises(ConfigError, match="mass"):
        params.replace(mass=-1.0)
    assert isinstance(heavier, VehicleParams)


def test_param_array_layout_matches_fields():
    from overtake_env.vehicle.params import P

    params = load_vehicle("compact_ev")
    arr = params.to_array()
    for member in P:
        if member.name in ("PACEJKA_A", "PACEJKA_B", "N_PARAMS"):
            continue
        assert arr[member] == getattr(params, member.name.lower()), member.name
    assert tuple(arr[P.PACEJKA_A:P.PACEJKA_A + 14]) == params.pacejka_a
    assert tuple(arr[P.PACEJKA_B:P.PACEJKA_B + 11]) == params.pacejka_b
    assert P.PACEJKA_B + 11 == P.N_PARAMS


def test_import_is_light():
    code = textwrap.dedent("""
        import sys
        import overtake_env, overtake_env.vehicle
        heavy = [m for m in ("torch", "pygame", "matplotlib", "stable_baselines3", "ray")
                 if m in sys.modules]
        print(",".join(heavy))
    """)
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "", f"import overtake_env loaded {out.stdout.strip()}"


def test_exponent_floats_parse_as_floats_in_overrides_and_files(tmp_path):
    """PyYAML's YAML 1.1 reads ``1e-4`` as a string; the project's loader reads it as a float."""
    from overtake_env.config import load_yaml, parse_overrides

    assert parse_overrides(["a.b=1e-4", "c=-2E+3", "d=3", "e=1e", "f=abc"]) == {
        "a": {"b": 1e-4}, "c": -2000.0, "d": 3, "e": "1e", "f": "abc"}
    path = tmp_path / "x.yaml"
    path.write_text("learning_rate: 1e-4\nn: 10\nname: 1e4x\n")
    data = load_yaml(path)
    assert data == {"learning_rate": 1e-4, "n": 10, "name": "1e4x"}
    assert isinstance(data["learning_rate"], float)


def test_files_and_arguments_that_are_no_config_give_config_errors(tmp_path):
    """Not UTF-8, nested too deeply, a whole text file as one value (not echoed back), a config=
    that is no mapping: each a ConfigError naming what it is, never a UnicodeDecodeError,
    RecursionError, ValueError or TypeError."""
    import gymnasium as gym

    from overtake_env.envs import load_env_config

    bad = tmp_path / "bad.yaml"
    bad.write_bytes(b"reward:\n  K_overtake: \xff\xfe\n")
    with pytest.raises(ConfigError, match="not UTF-8"):
        load_env_config(bad)
    bad.write_text("a: " + "[" * 5000 + "]" * 5000 + "\n")
    with pytest.raises(ConfigError, match="nested too deeply"):
        load_env_config(bad)
    bad.write_text("a line of some system file " * 100 + "\n")
    with pytest.raises(ConfigError, match="must hold a mapping") as err:
        load_env_config(bad)
    assert len(str(err.value)) < 400 and "characters" in str(err.value)
    for config in ("abc", 42, [("reward.K_overtake", 1.0)]):
        with pytest.raises(ConfigError, match="expected a mapping of overrides"):
            gym.make("overtake/Rural-v0", config=config)
        with pytest.raises(ConfigError, match="expected a mapping of overrides"):
            gym.make_vec("overtake/Rural-v0", num_envs=2, config=config)


def test_the_table_of_config_keys_is_up_to_date():
    """docs/config_keys.md is generated from the config classes and YAML files (docs/config_keys.py)."""
    import subprocess
    import sys
    from pathlib import Path

    root = Path(__file__).resolve().parents[1]
    res = subprocess.run([sys.executable, str(root / "docs" / "config_keys.py"), "--check"],
                         capture_output=True, text=True, cwd=root)
    assert res.returncode == 0, res.stderr


def test_the_readme_scenario_example_loads(tmp_path):
    """The worked example of the README's "Add a scenario" loads from outside configs/ and changes what
    it says."""
    import re
    from pathlib import Path

    import gymnasium as gym

    readme = (Path(__file__).resolve().parents[1] / "README.md").read_text()
    section = readme.split("## Add a scenario", 1)[1]
    text = re.search(r"```yaml\n(.*?)```", section, re.S).group(1)
    (tmp_path / "wet_rural.yaml").write_text(text)
    env = gym.make("overtake/Rural-v0", scenario=str(tmp_path / "wet_rural.yaml"))
    cfg = env.unwrapped.config
    assert cfg.scenario == "wet_rural" and cfg.road.speed_limit == 22.2
    assert cfg.traffic.oncoming_density == 6.0
    assert env.unwrapped.sim.params.road_friction == 0.6
    env.reset(seed=0)
