"""otdf.make_env follows the Gymnasium API; otdf.evaluate runs a batch policy and normalizes."""
import numpy as np
import pytest

import otdf


def test_spaces_reset_step():
    env = otdf.make_env("hopper", max_episode_steps=5)
    assert env.observation_space.shape == (11,) and env.action_space.shape == (3,)
    assert env.action_space.dtype == np.float32 and env.observation_space.dtype == np.float64
    np.testing.assert_array_equal(env.action_space.low, -1)
    np.testing.assert_array_equal(env.action_space.high, 1)
    env.action_space.seed(0)
    samples = np.array([env.action_space.sample() for _ in range(200)])
    assert samples.shape == (200, 3) and samples.min() >= -1 and samples.max() <= 1 and samples.std() > 0.4
    assert env.action_space.contains(samples[0]) and not env.action_space.contains(samples[0] + 3)
    obs, info = env.reset(seed=7)
    assert obs.shape == (11,) and obs.dtype == np.float64 and info == {}
    assert env.observation_space.contains(obs)
    np.testing.assert_array_equal(env.reset(seed=7)[0], obs)  # a seed restarts the stream
    assert not np.array_equal(env.reset()[0], obs)           # no seed continues it
    env.reset(seed=7)
    steps = [env.step(np.zeros(3)) for _ in range(5)]
    o, r, terminated, truncated, info = steps[0]
    assert o.shape == (11,) and isinstance(r, float) and isinstance(terminated, bool) and info == {}
    assert [s[3] for s in steps] == [False] * 4 + [True]  # truncated at max_episode_steps


def test_shift_changes_dynamics_and_errors():
    def run(shift):
        env = otdf.make_env("halfcheetah", shift)
        env.reset(seed=1)
        return [env.step(np.full(6, 0.5))[0] for _ in range(20)][-1]
    assert not np.allclose(run("none"), run("kinematic"))
    with pytest.raises(ValueError, match="unknown shift 'tilt'"):
        otdf.make_env("halfcheetah", "tilt")
    with pytest.raises(ValueError, match="robot"):
        otdf.make_env("humanoid")
    env = otdf.make_env("halfcheetah")
    with pytest.raises(ValueError, match="reset"):
        env.step(np.zeros(6))
    env.reset(seed=0)
    with pytest.raises(ValueError, match="action has 2 values, expected 6"):
        env.step(np.zeros(2))


def test_evaluate_batched_and_normalized():
    env = otdf.make_env("halfcheetah", "kinematic", max_episode_steps=40)
    calls = []

    def policy(obs):
        calls.append(obs.shape)
        return np.zeros((obs.shape[0], 6))
    r = otdf.evaluate(policy, env, episodes=3, seed=5)
    assert calls == [(3, 17)] * 40  # one batch per step, all episodes together
    assert list(r["lengths"]) == [40, 40, 40]
    # OTDF's kinematic references for HalfCheetah: min -280.178953, max 7065.03.
    np.testing.assert_allclose(r["normalized"], 100 * (r["returns"] + 280.178953) / (7065.03 + 280.178953))
    assert r["mean_return"] == pytest.approx(r["returns"].mean())
    again = otdf.evaluate(policy, env, episodes=3, seed=5)
    assert np.array_equal(again["returns"], r["returns"])
    with pytest.raises(ValueError, match="returned a 3x2 batch, expected 3x6"):
        otdf.evaluate(lambda o: np.zeros((o.shape[0], 2)), env, episodes=3, seed=0)
    with pytest.raises(ZeroDivisionError):
        otdf.evaluate(lambda o: 1 / 0, env, episodes=1, seed=0)


def test_integer_arguments_name_the_parameter():
    """Out of range: ValueError naming the parameter (it was a TypeError listing the signature)."""
    env = otdf.make_env("hopper", max_episode_steps=5)
    with pytest.raises(ValueError, match=r"^seed must be in \[0, 18446744073709551615\], got -1$"):
        env.reset(seed=-1)
    with pytest.raises(ValueError, match="^seed must be in"):
        env.reset(seed=2**64)
    with pytest.raises(TypeError, match="^seed must be an integer, got float$"):
        env.reset(seed=1.5)
    np.testing.assert_array_equal(env.reset(seed=np.uint64(2**64 - 1))[0], env.reset(seed=2**64 - 1)[0])
    policy = lambda o: np.zeros((o.shape[0], 3))  # noqa: E731
    with pytest.raises(ValueError, match="^seed must be in"):
        otdf.evaluate(policy, env, episodes=1, seed=-1)
    with pytest.raises(ValueError, match="^episodes must be in"):
        otdf.evaluate(policy, env, episodes=2**40)
