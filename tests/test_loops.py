"""The loop registry and what it generates: one source of each loop's defaults, engines that
name no loop, and the contract a loop's step is held to."""

from dataclasses import fields
from pathlib import Path

import pytest
import yaml

from wmr_exp.core.columns import COLUMNS, LOOP_COLUMNS
from wmr_exp.core.controllers.loop import InnerIn, Loop, param_values
from wmr_exp.core.controllers.registry import all_loops, find, is_builtin
from wmr_exp.experiment.compose import compose_plain

ROOT = Path(__file__).resolve().parent.parent
BUILTIN = [lp for lp in all_loops() if is_builtin(lp)]


def test_the_builtin_loops():
    names = {(lp.part, lp.name) for lp in BUILTIN}
    assert names == {("outer", "paper"), ("outer", "kanayama"), ("inner", "asmc"), ("inner", "smc"),
                     ("inner", "super_twisting"), ("inner", "velocity"), ("inner", "ideal"),
                     ("inner", "asmc_sigma"), ("inner", "asmc_emod"), ("inner", "asmc_proj"), ("inner", "asmc_qe"),
                     ("inner", "asmc_bl")}
    for lp in BUILTIN:
        assert set(lp.columns) <= set(LOOP_COLUMNS) <= set(COLUMNS)


@pytest.mark.parametrize("loop", BUILTIN, ids=lambda lp: f"{lp.part}-{lp.name}")
def test_config_options_are_generated_from_the_dataclass(loop):
    """controller/<part>=<name> is the dataclass's defaults, nothing else (no YAML repeats them)."""
    node = compose_plain([f"controller/{loop.part}={loop.name}"])["controller"][loop.part]
    assert node == {"kind": loop.name, **loop.defaults()}
    assert not (ROOT / "conf" / "controller" / loop.part / f"{loop.name}.yaml").exists()


def test_presets_set_only_what_differs_from_the_defaults():
    presets = sorted((ROOT / "conf" / "controller").glob("*.yaml"))
    assert {p.stem for p in presets} >= {"paper", "classic_smc", "classic_smc_bl", "super_twisting"}
    for path in presets:
        data = yaml.safe_load(path.read_text())
        chosen = {k: v for d in data["defaults"] if isinstance(d, dict) for k, v in d.items()}
        for part in ("outer", "inner"):
            defaults = find(part, chosen[part]).defaults()
            for key, value in (data.get(part) or {}).items():
                assert key in defaults and value != defaults[key], f"{path.name}: {part}.{key} = {value!r}"


def test_engine_templates_name_no_loop():
    """The engines reach loops only through the bound step functions and named tuples."""
    text = "".join((ROOT / "wmr_exp" / "core" / f).read_text() for f in ("engine.py", "ideal_engine.py",
                                                                         "engine_build.py", "simulate.py"))
    for lp in BUILTIN:
        assert f"'{lp.name}'" not in text and f'"{lp.name}"' not in text, lp.name
    for word in ("inner_kind", "outer_kind", "ip[", "op[", "asmc", "kanayama", "xi_init"):
        assert word not in text, word


def test_parameter_tuple_follows_the_dataclass():
    asmc = find("inner", "asmc")
    params = asmc.params(adaptation="deadzone", xi_init=[0.1, 0.2, 0.3])
    values = param_values(params)
    assert asmc.param_tuple._fields == tuple(f.name for f in fields(params))
    named = asmc.param_tuple(*values)
    assert named.beta1 == 5.0 and named.adaptation == 1 and named.xi_init == (0.1, 0.2, 0.3)
    assert asmc.initial_state(params) == (0.0,) * 6 + (0.1, 0.2, 0.3)
    assert asmc.state_tuple._fields[-3:] == ("xi_0", "xi_1", "xi_2")


def test_a_step_runs_as_plain_python_too():
    """Called from Python a step is its Python function (the engine compiles it): ASMC at
    mu_e = 0 on the first sample gives s = 0 and the torque of mu_c' alone, G^-1 mu_c'."""
    asmc = find("inner", "asmc")
    p = asmc.param_tuple(*param_values(asmc.params()))
    z = asmc.state_tuple(*asmc.initial_state(asmc.params()))
    u = InnerIn(x=0.0, y=0.0, theta=0.0, v=1.0, omega=0.5, x_e=0.0, y_e=0.0, theta_e=0.0, v_c=1.0, omega_c=0.5, dv_c=0.2, domega_c=-0.1,
                v_e=0.0, omega_e=0.0, m=4.0, I=2.5, b=0.25, r=0.05, k=0, dt=1e-3)
    tau_1, tau_2, z_next, (s1, s2, xi0, xi1, xi2, d_hat) = asmc.step(p, z, u)
    assert (s1, s2, d_hat) == (0.0, 0.0, 0.0)
    assert tau_1 == pytest.approx(0.5 * 0.05 * (4.0 * 0.2 + 2.5 * -0.1 / 0.25))
    assert tau_2 == pytest.approx(0.5 * 0.05 * (4.0 * 0.2 - 2.5 * -0.1 / 0.25))
    assert len(z_next) == len(asmc.state)


def test_a_loop_declares_only_known_columns_and_one_name_per_loop():
    from dataclasses import dataclass

    @dataclass
    class NoParams:
        pass

    with pytest.raises(ValueError, match="not loop columns"):
        Loop("inner", "x", NoParams, None, columns=("s_3",))
    with pytest.raises(ValueError, match="already defined by wmr_exp.core.controllers.asmc"):
        from wmr_exp.core.controllers.registry import register

        register(Loop("inner", "asmc", NoParams, None, module="somebody_else.loops"))
