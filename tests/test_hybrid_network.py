"""The hybrid's network from Python: ``HybridConfig(network=...)`` starts the controller from
the given weights, ``res.final_network`` gives the adapted ones back, and learning carries
over from run to run (simulate, simulate_many with and without an executor, sweep)."""

from __future__ import annotations

import concurrent.futures as cf
import pickle
from typing import Any

import numpy as np
import pytest

import slidercrank as sc

#: The tuned adaptation's projection radius around the offline weights (Adaptation::tuned).
TUNED_RADIUS = 30.0


def _short(**kw: Any) -> dict[str, Any]:
    return {"t_final": 2.0, **kw}


def test_the_tuned_network_given_explicitly_is_bit_for_bit_the_default() -> None:
    default = sc.simulate("hybrid", **_short())
    given = sc.simulate(sc.HybridConfig(network=sc.SRWNN.tuned()), **_short())
    assert given == default
    assert np.array_equal(given.force, default.force)
    paper = sc.simulate("hybrid", preset="paper", **_short())
    paper_given = sc.simulate(sc.HybridConfig(preset="paper", network=sc.SRWNN.paper()), **_short())
    assert paper_given == paper


def test_the_given_weights_drive_the_controller() -> None:
    # The tuned network with the output weights and the linear part zeroed adds no force.
    net = sc.SRWNN.tuned()
    w = net.weights
    lay = net.layout()
    w[lay["a"]] = 0.0
    w[lay["w"]] = 0.0
    net.weights = w
    res = sc.simulate(sc.HybridConfig(network=net, adapt=False), t_final=0.5)
    assert np.all(res.u_nn == 0.0)
    assert np.any(sc.simulate("hybrid", t_final=0.5).u_nn != 0.0)


def test_without_adaptation_the_final_network_is_the_start() -> None:
    net = sc.SRWNN.tuned()
    res = sc.simulate(sc.HybridConfig(network=net, adapt=False), **_short())
    assert res.final_network is not None
    assert res.final_network == net
    # Another size: 5 inputs, 4 nodes.
    small = sc.SRWNN(5, 4, seed=3)
    w = small.weights
    w[small.layout()["w"]] = 0.0
    small.weights = w
    res = sc.simulate(sc.HybridConfig(network=small, adapt=False), **_short())
    assert res.final_network == small
    # The network's configuration comes along (here a larger dilation guard).
    guarded = sc.SRWNN(5, 8, weights=net.weights, d_min=2e-3, sensitivity_limit=1e6)
    res = sc.simulate(sc.HybridConfig(network=guarded, adapt=False), **_short())
    assert res.final_network == guarded
    assert (res.final_network.d_min, res.final_network.sensitivity_limit) == (2e-3, 1e6)


def test_with_adaptation_the_final_network_moves_within_the_projection_radius() -> None:
    net = sc.SRWNN.tuned()
    res = sc.simulate(sc.HybridConfig(network=net), **_short())
    end = res.final_network
    assert end is not None and end != net
    assert (end.n_inputs, end.n_wavelons, end.d_min) == (5, 8, net.d_min)
    assert np.all(np.isfinite(end.weights))
    assert np.linalg.norm(end.weights - net.weights) <= TUNED_RADIUS * (1 + 1e-12)
    # A tight radius binds: the weights end on (or inside) it, not beyond.
    tight = sc.simulate(sc.HybridConfig(network=net, radius=0.05), **_short()).final_network
    assert tight is not None
    dist = float(np.linalg.norm(tight.weights - net.weights))
    assert 0.0 < dist <= 0.05 * (1 + 1e-9)


def test_the_final_network_is_memory_free_and_reports_its_norm() -> None:
    res = sc.simulate("hybrid", **_short())
    end = res.final_network
    assert end is not None
    assert not end.memory.any()
    assert end.weight_norm() == pytest.approx(res.weight_norm[-1], rel=1e-12)


def test_learning_carries_over_on_the_heavier_plant() -> None:
    # The 1.3x plant, the paper's reference, the observer in the loop, 10 s, metrics over
    # [2.5, 10] s: the second run starts where the first one's adaptation ended.
    kw: dict[str, Any] = {
        "plant": sc.SliderCrank().scaled_inertia(1.3),
        "reference": sc.Sine(),
        "t_final": 10.0,
        "window": (2.5, 10.0),
    }
    first = sc.simulate(sc.HybridConfig(), **kw)
    second = sc.simulate(sc.HybridConfig(network=first.final_network), **kw)
    assert first.completed and second.completed
    rms1, rms2 = first.metrics["rms_e4"], second.metrics["rms_e4"]
    # The tuned law learns the heavier plant within the first run (e-modification, no freeze
    # under saturation), so a second adaptive run gains little (measured 0.0562 -> 0.0529 mm):
    # it must not be worse.
    assert rms2 < rms1, (rms1, rms2)
    assert second.metrics["max_force"] <= 40.0
    # What the first run learned is in its final network: with adaptation off, that network
    # tracks the heavier plant far better than the offline one (measured 0.121 against
    # 0.265 mm).
    frozen = {**kw}
    fresh = sc.simulate(sc.HybridConfig(adapt=False), **frozen)
    carried = sc.simulate(sc.HybridConfig(network=first.final_network, adapt=False), **frozen)
    assert carried.metrics["rms_e4"] < 0.6 * fresh.metrics["rms_e4"], (
        fresh.metrics["rms_e4"],
        carried.metrics["rms_e4"],
    )


def test_a_network_of_the_wrong_size_is_a_value_error_naming_both() -> None:
    with pytest.raises(ValueError, match=r"network has 5 inputs and 8 nodes.*'paper'.*needs 2"):
        sc.HybridConfig(preset="paper", network=sc.SRWNN.tuned())
    # Without a preset of its own the config's preset is known only at the run.
    cfg = sc.HybridConfig(network=sc.SRWNN.paper())
    with pytest.raises(
        ValueError, match=r"network has 2 inputs and 2 nodes.*'extended'.*needs 5 inputs"
    ):
        sc.simulate(cfg, t_final=0.1)
    assert sc.simulate(cfg, preset="paper", t_final=0.1).completed
    with pytest.raises(ValueError, match=r"network has 3 inputs and 4 nodes.*needs 5 inputs"):
        sc.HybridConfig(network=sc.SRWNN(3, 4))
    with pytest.raises(ValueError, match=r"scenarios\[1\]: network has 2 inputs"):
        sc.simulate_many([{"t_final": 0.1}, {"controller": cfg, "t_final": 0.1}])


@pytest.mark.parametrize(
    "bad", [[0.0] * 133, sc.SRWNN.tuned().to_bytes(), "tuned", np.zeros(133), 1.0]
)
def test_a_network_that_is_not_an_srwnn_is_a_type_error(bad: Any) -> None:
    with pytest.raises(TypeError, match=r"^network must be an sc\.SRWNN"):
        sc.HybridConfig(network=bad)
    with pytest.raises(TypeError, match=r"network must be an sc\.SRWNN"):
        sc.simulate({"kind": "hybrid", "network": bad}, t_final=0.1)


def test_only_the_hybrid_takes_a_network() -> None:
    with pytest.raises(ValueError, match="network"):
        sc.simulate({"kind": "pid", "network": sc.SRWNN.tuned()}, t_final=0.1)


@pytest.mark.parametrize("kind", ["pid", "smc", "computed_torque", "computed_torque_full", "wnn"])
def test_controllers_without_an_srwnn_have_no_final_network(kind: str) -> None:
    assert sc.simulate(kind, t_final=0.2).final_network is None


def test_config_equality_pickling_and_copy_semantics() -> None:
    net = sc.SRWNN.tuned()
    a = sc.HybridConfig(network=net, kb=900.0)
    assert a == sc.HybridConfig(network=sc.SRWNN.tuned(), kb=900.0)
    assert hash(a) == hash(sc.HybridConfig(network=sc.SRWNN.tuned(), kb=900.0))
    assert a != sc.HybridConfig(kb=900.0)
    assert a != sc.HybridConfig(network=sc.SRWNN(5, 8, seed=1), kb=900.0)
    assert pickle.loads(pickle.dumps(a)) == a
    assert a.network == net and a.network is not net
    assert "network=SRWNN(n_inputs=5, n_wavelons=8" in repr(a)
    assert sc.HybridConfig().network is None
    # The config holds a copy: changing the network afterwards does not change it.
    w = net.weights
    w[0] += 1.0
    net.weights = w
    assert a.network != net


def test_results_with_a_final_network_pickle_and_compare() -> None:
    res = sc.simulate("hybrid", t_final=0.5)
    back = pickle.loads(pickle.dumps(res))
    assert back == res and back.final_network == res.final_network
    other = sc.simulate("hybrid", t_final=0.5, seed=1, noise_std=1e-6)
    assert other != res
    assert "final_network" not in res.to_dict()


def test_batch_paths_equal_simulate() -> None:
    first = sc.simulate("hybrid", **_short())
    net = first.final_network
    assert net is not None
    cfg = sc.HybridConfig(network=net)
    single = sc.simulate(cfg, **_short())
    scenarios = [
        {"controller": cfg, **_short()},
        {"controller": {"kind": "hybrid", "network": net}, **_short()},
    ]
    local = sc.simulate_many(scenarios)
    assert local == [single, single]
    # The executor path ships scenarios and results between processes as pickles.
    for s in scenarios:
        assert pickle.loads(pickle.dumps(s)) == s
    with cf.ProcessPoolExecutor(max_workers=1) as ex:
        remote = sc.simulate_many(scenarios, executor=ex, chunk_size=1)
    assert remote == [single, single]
    assert remote[0].final_network == single.final_network


def test_sweep_keeps_the_network_and_can_vary_it() -> None:
    net = sc.simulate("hybrid", **_short()).final_network
    assert net is not None
    base = {"controller": sc.HybridConfig(network=net), **_short()}
    _, runs, _ = sc.sweep(base, grid={"controller.radius": [1.0, 30.0]})
    assert len(runs) == 2
    assert runs[1] == sc.simulate(sc.HybridConfig(network=net, radius=30.0), **_short())
    _, runs, _ = sc.sweep(
        {"controller": "hybrid", **_short()},
        grid={"controller.network": [sc.SRWNN.tuned(), net]},
    )
    assert runs[0] == sc.simulate("hybrid", **_short())
    assert runs[1] == sc.simulate(sc.HybridConfig(network=net), **_short())
