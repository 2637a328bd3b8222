import functools
import math

import numpy as np
import pytest
import torch
from tensordict import TensorDict

import qe.envs  # noqa: F401
from qe.envs import PointEnv, PointGymEnv, PointWorld, TrapShape
from qe.envs.point import DIRECTIONS, PointState
from qe.evaluation.policy import MLPPolicy
from qe.evaluation.records import Jobs, assemble
from qe.evaluation.rollout import EpisodeStream
from qe.evaluation.tasks import make_gym_env, make_torchrl_gym_env
from qe.evaluation.work import LocalWork
from tests.builders import env_task, paper_trap, point_robot


def run(env, actions):
    td = env.reset()
    for a in actions:
        td["action"] = a
        td = env.step(td)["next"]
    return td


HUMANOID = {"opening": 2.5 / 35, "depth": 3.0 / 35, "width": 3.0 / 35}  # Conti et al.'s trap, exactly
WIDE = TrapShape(opening=0.1, depth=0.3, width=0.7)  # the earlier point robot's trap, for a 10 m reach
VELOCITY = {"dynamics": "velocity", "max_steps": 100}


CLAMPED = {"dynamics": "clamped_unicycle"}  # the earlier studies' robot, where a test is about its limits
SMOOTH = {"dynamics": "unicycle"}
DIAGNOSED = {"diagnostics": True}  # the distance, outside and saturation shares reported


def steer_towards(env, headings):
    """Full-throttle, steering actions that turn each robot towards its target heading (rad)."""
    h = env._state.heading
    steer = ((headings - h) / env.world.turn_rate).clamp(-1.0, 1.0)
    if env.world.dynamics == "unicycle":  # through tanh: full throttle, and the steer that gives ``steer``
        return torch.stack([torch.full_like(h, 10.0), torch.atanh(steer.clamp(-0.999999, 0.999999))], dim=1)
    if env.world.dynamics == "soft_reversing_unicycle":  # through softsign a / (1 + |a|): its inverse
        steer = steer.clamp(-0.9999, 0.9999)
        return torch.stack([torch.full_like(h, 1e4), steer / (1 - steer.abs())], dim=1)
    return torch.stack([torch.ones_like(h), steer], dim=1)


def drive(env, headings, steps):
    td = env.reset()
    for _ in range(steps):
        td["action"] = steer_towards(env, headings)
        td = env.step(td)["next"]
    return td


def test_trap_shape_is_the_humanoid_trap_in_units_of_the_reach():
    world = PointWorld(**point_robot(trap=TrapShape(**HUMANOID)))
    assert world.reach == pytest.approx(35.0)
    trap = world.trap
    assert (trap.opening_x, trap.depth, trap.half_width) == pytest.approx((2.5, 3.0, 1.5))
    assert trap.front_x == pytest.approx(5.5) and trap.thickness == 0.2
    wide = PointWorld(**point_robot(max_steps=100, trap=WIDE)).trap
    assert (wide.opening_x, wide.depth, wide.half_width) == pytest.approx((1.0, 3.0, 3.5))


@pytest.mark.parametrize("bad", [{"width": 0.0}, {"depth": -1.0}, {"opening": float("nan")}])
def test_trap_shape_rejects_non_positive_fractions(bad):
    with pytest.raises(ValueError, match="positive fraction of the reach"):
        TrapShape(**{**HUMANOID, **bad})


def test_unicycle_starts_at_rest_and_its_speed_relaxes_towards_the_throttle_both_ways():
    env = PointEnv(3, **point_robot(max_steps=30, **SMOOTH))
    td = env.reset()
    assert torch.equal(td["bc"], torch.zeros(3, 2))
    assert torch.equal(td["observation"], torch.tensor([[0.0, 1.0, 0.0, 0.0, 0.0]] * 3))
    throttle = torch.tensor([0.5, 5.0, -0.5])
    for _ in range(30):
        td["action"] = torch.stack([throttle, torch.zeros(3)], dim=1)
        td = env.step(td)["next"]
    # speed_t = top · tanh(throttle) · (1 − 0.9^t): a 10-step time constant, no hard limit
    target = 0.1 * torch.tanh(throttle)
    assert env._state.speed.tolist() == pytest.approx((target * (1 - 0.9**30)).tolist(), rel=1e-4)
    walked = target * sum(1 - 0.9 ** (t + 1) for t in range(30))
    assert td["bc"][:, 0].tolist() == pytest.approx(walked.tolist(), rel=1e-4)
    assert float(td["bc"][2, 0]) < 0 and torch.allclose(td["fitness"], td["bc"][:, 0])  # backwards
    assert float(td["observation"][2, 4]) < 0  # it sees its (negative) speed


def test_no_small_change_of_an_action_leaves_the_unicycles_path_unchanged():
    """No flat region: a throttle below zero at rest moves the robot backwards, a saturated throttle or
    steering still moves with the policy's output, so any two actions give two paths."""
    env = PointEnv(4, **point_robot(max_steps=50, **SMOOTH))
    actions = torch.tensor([[-3.0, 0.0], [-3.1, 0.0], [4.0, 3.0], [4.0, 3.1]])
    td = run(env, [actions] * 50)
    bc = td["bc"]
    assert float(bc[0, 0]) < -1.0 and not torch.equal(bc[0], bc[1])
    assert not torch.equal(bc[2], bc[3])


def test_clamped_unicycle_starts_at_rest_facing_x_and_accelerates_within_bounds():
    env = PointEnv(2, **point_robot(max_steps=30, **CLAMPED))
    td = env.reset()
    assert torch.equal(td["bc"], torch.zeros(2, 2))
    assert torch.equal(td["observation"], torch.tensor([[0.0, 1.0, 0.0, 0.0, 0.0]] * 2))
    for _ in range(30):
        td["action"] = torch.tensor([[1.0, 0.0], [5.0, 0.0]])  # throttle past 1 is clipped
        td = env.step(td)["next"]
    ramp = sum(min(0.01 * (t + 1), 0.1) for t in range(30))  # 10 steps from rest to top speed
    assert td["bc"][:, 0].tolist() == pytest.approx([ramp, ramp], abs=1e-4)
    assert torch.equal(td["bc"][:, 1], torch.zeros(2)) and torch.allclose(td["fitness"], td["bc"][:, 0])
    assert td["observation"][0].tolist() == pytest.approx([0.0, 1.0, 1.0, 0.0, 1.0], abs=1e-5)


def test_clamped_unicycle_cannot_reverse_and_turns_at_a_bounded_rate():
    env = PointEnv(1, **point_robot(max_steps=20, **CLAMPED))
    td = env.reset()
    for _ in range(20):
        td["action"] = torch.tensor([[-1.0, 3.0]])  # brake (at rest: stays) and steer hard
        td = env.step(td)["next"]
    assert torch.equal(td["bc"], torch.zeros(1, 2))
    assert float(env._state.heading[0]) == pytest.approx(20 * 0.05)
    sin_rel, cos_rel = td["observation"][0, :2].tolist()
    assert (sin_rel, cos_rel) == pytest.approx((-math.sin(1.0), math.cos(1.0)), abs=1e-6)


def test_reversing_unicycle_drives_backwards_within_its_clipped_limits():
    env = PointEnv(2, **point_robot(max_steps=30, dynamics="reversing_unicycle", **DIAGNOSED))
    td = run(env, [torch.tensor([[-1.0, 0.0], [-5.0, 0.0]])] * 30)
    ramp = sum(min(0.01 * (t + 1), 0.1) for t in range(30))  # the clamped robot's ramp, backwards
    assert td["bc"][:, 0].tolist() == pytest.approx([-ramp, -ramp], abs=1e-4)
    assert env._state.speed.tolist() == pytest.approx([-0.1, -0.1])
    assert td["at_rest"].tolist() == [0.0, 0.0] and td["throttle_saturated"].tolist() == [1.0, 1.0]


def test_soft_reversing_unicycle_has_no_flat_tail_where_the_clip_has_one():
    """Controls past ±1 still steer it differently (softsign), where the reversing robot's clip makes
    them one path; its speed keeps the hard limits and the reverse gear."""
    actions = [torch.tensor([[1.0, 5.0], [1.0, 150.0], [-50.0, 0.0]])] * 60
    soft = PointEnv(3, **point_robot(max_steps=60, dynamics="soft_reversing_unicycle", **DIAGNOSED))
    clipped = PointEnv(3, **point_robot(max_steps=60, dynamics="reversing_unicycle"))
    td_soft, td_clipped = run(soft, actions), run(clipped, actions)
    assert torch.equal(td_clipped["bc"][0], td_clipped["bc"][1])  # one path past the clip
    assert not torch.allclose(td_soft["bc"][0], td_soft["bc"][1], atol=1e-3)
    assert float(soft._state.heading[1]) == pytest.approx(60 * 0.05 * 150 / 151, rel=1e-5)
    assert float(soft._state.speed[2]) == pytest.approx(-0.1) and float(td_soft["bc"][2, 0]) < -4.0
    assert td_soft["steer_saturated"].tolist() == pytest.approx([0.0, 1.0, 0.0])  # |softsign| > 0.99 past 99
    assert td_soft["throttle_saturated"][2] > 0.8  # at the speed's limit most of the way


def test_unicycle_observation_holds_no_position_and_no_clock():
    """Two robots at different places and times, with the same heading, speed and last move, see the same."""
    env = PointEnv(2, **point_robot(max_steps=100, **CLAMPED))
    td = env.reset()
    for t in range(60):
        td["action"] = torch.tensor([[1.0, 0.0], [1.0 if t >= 20 else 0.0, 0.0]])
        td = env.step(td)["next"]
    assert float(td["bc"][0, 0]) > float(td["bc"][1, 0]) + 1.0
    assert torch.allclose(td["observation"][0], td["observation"][1], atol=1e-6)


@pytest.mark.parametrize("dynamics", ["clamped_unicycle", "unicycle"])
def test_unicycle_is_trapped_going_straight_and_escapes_by_a_detour(dynamics):
    env = PointEnv(4, **point_robot(trap=paper_trap(), dynamics=dynamics))
    td = drive(env, torch.tensor([0.0, 0.7, -0.7, 0.3]), 350)
    face = env.world.trap.front_x - env.world.trap.thickness / 2
    assert float(td["fitness"][0]) == pytest.approx(face + 0.5 * 0.1)  # pinned, pressing at top speed
    assert td["escaped"].tolist() == [False, True, True, False]
    assert float(td["fitness"][1]) > 25.0 and float(td["bc"][2, 1]) < -20.0
    # 17°: into the trap, along the side wall (sliding) into the corner at the front wall
    assert float(td["bc"][3, 0]) == pytest.approx(face + 0.5 * 0.1 * math.cos(0.3), abs=1e-4)
    assert float(td["bc"][3, 1]) == pytest.approx(1.5 - 0.1 + 0.5 * 0.1 * math.sin(0.3), abs=1e-4)
    assert td["observation"][3, 2:4].tolist() == pytest.approx([0.0, 0.0], abs=1e-6)  # pinned: no move


def test_the_clamped_unicycle_counts_the_steps_its_controls_are_saturated_and_at_rest():
    env = PointEnv(3, **point_robot(max_steps=40, **CLAMPED, **DIAGNOSED))
    td = env.reset()
    for t in range(40):
        # braking at rest; full throttle (top speed from step 10, where it pushes past the limit) with
        # the steering beyond ±1 for the first 10 steps; throttle 0.3, straight (0.099 after 33 steps)
        td["action"] = torch.tensor([[-0.5, 0.0], [1.0, 2.0 if t < 10 else 0.0], [0.3, 0.0]])
        td = env.step(td)["next"]
    assert td["at_rest"].tolist() == pytest.approx([1.0, 0.0, 0.0])
    assert td["steer_saturated"].tolist() == pytest.approx([0.0, 10 / 40, 0.0])
    # throttle: braking at zero speed every step; |throttle| = 1 every step; pushing past top speed
    # from the 34th step, where it would first go over it
    assert td["throttle_saturated"].tolist() == pytest.approx([1.0, 1.0, 7 / 40])
    assert torch.allclose(td["distance"], td["bc"].norm(dim=1))


def test_the_unicycle_counts_the_steps_its_tanh_is_flat_and_at_rest():
    env = PointEnv(3, **point_robot(max_steps=40, **SMOOTH, **DIAGNOSED))
    td = env.reset()
    for t in range(40):
        # no throttle at all (at rest throughout); tanh(3) > 0.99 with the steering flat for 10 steps;
        # throttle 1 (tanh 0.76) with the steering at tanh(2) = 0.964, not flat
        td["action"] = torch.tensor([[0.0, 0.0], [3.0, 3.0 if t < 10 else 0.0], [1.0, 2.0]])
        td = env.step(td)["next"]
    assert td["at_rest"].tolist() == pytest.approx([1.0, 0.0, 0.0])  # at rest: below 1% of the top speed
    assert td["throttle_saturated"].tolist() == pytest.approx([0.0, 1.0, 0.0])
    assert td["steer_saturated"].tolist() == pytest.approx([0.0, 10 / 40, 0.0])


def test_outside_the_u_is_away_from_it_neither_within_its_walls_nor_near_the_start():
    env = PointEnv(5, **point_robot(trap=paper_trap(), **DIAGNOSED))
    td = drive(env, torch.tensor([0.0, 0.7, 0.3, math.pi, -1.45]), 350)
    # pinned at the front wall, past it, in the corner, behind the start, far below beside it
    assert td["outside"].tolist() == [False, True, False, True, True]
    assert td["escaped"].tolist() == [False, True, False, False, False]
    assert float(td["bc"][4, 0]) < 5.5 and float(td["bc"][4, 1]) < -20  # beside: x short of the wall
    short = drive(
        PointEnv(1, **point_robot(trap=paper_trap(), max_steps=20, **DIAGNOSED)), torch.tensor([0.0]), 20
    )
    assert float(short["bc"][0, 0]) < 2.5 and not bool(short["outside"][0])  # not yet at the mouth


def test_diagnostics_are_reported_only_when_asked_and_alike_by_the_gymnasium_env():
    plain = PointWorld(**point_robot(trap=paper_trap()))
    assert set(plain.results(PointState.initial(DIRECTIONS[:1]))) == {
        "observation",
        "fitness",
        "bc",
        "escaped",
    }
    single = PointGymEnv(**point_robot(trap=paper_trap(), **DIAGNOSED))
    single.reset(seed=0)
    for _ in range(50):
        _, _, _, _, info = single.step(np.array([1.0, 0.5], dtype=np.float32))
    batched = PointEnv(1, **point_robot(trap=paper_trap(), **DIAGNOSED))
    td = run(batched, [torch.tensor([[1.0, 0.5]])] * 50)
    for key in ("distance", "outside", "throttle_saturated", "steer_saturated", "at_rest"):
        assert float(info[key]) == pytest.approx(float(td[key][0]), abs=1e-6), key
    assert info["outside"].dtype == np.bool_ and info["distance"].dtype == np.float32


def test_walls_stop_at_the_first_face_entered():
    world = PointWorld(**point_robot(trap=TrapShape(**HUMANOID)))
    pos = np.array([[5.35, 0.0], [5.35, 1.35], [2.45, 1.5], [5.7, 0.0]], np.float32)
    delta = np.array([[0.1, 0.0], [0.1, 0.0], [0.1, 0.0], [-0.1, 0.0]], np.float32)
    new, blocked = world.collide(pos, delta)
    assert new[:, 0].tolist() == pytest.approx([5.4, 5.4, 2.5, 5.6])
    assert blocked[:, 0].tolist() == pytest.approx([0.05, 0.05, 0.05, -0.0], abs=1e-6)


def test_velocity_robot_moves_at_speed_and_reports_fitness_and_bc():
    env = PointEnv(2, **point_robot(max_steps=10, speed=0.1, dynamics="velocity"))
    td = run(env, [torch.tensor([[1.0, 0.0], [3.0, 4.0]])] * 10)
    assert torch.allclose(
        td["bc"], torch.tensor([[1.0, 0.0], [0.6, 0.8]]), atol=1e-5
    )  # projected on the disc
    assert torch.allclose(td["fitness"], td["bc"][:, 0])
    assert td["done"].all() and td["truncated"].all() and not td["terminated"].any()


def test_frozen_after_the_episode_ends():
    env = PointEnv(1, **point_robot(max_steps=3, dynamics="velocity"))
    td = run(env, [torch.tensor([[1.0, 0.0]])] * 6)
    assert float(td["bc"][0, 0]) == pytest.approx(0.3)


def test_trap_wall_stops_a_robot_driven_into_it_and_walls_slide():
    env = PointEnv(3, **point_robot(trap=WIDE, compliance=0.0, **VELOCITY))
    trap = env.world.trap
    td = run(env, [torch.tensor([[1.0, 0.0], [1.0, 1.0], [0.0, 1.0]])] * 100)
    face = trap.front_x - trap.thickness / 2
    assert float(td["bc"][0, 0]) == pytest.approx(face)
    assert float(td["bc"][1, 0]) == pytest.approx(face)  # slid along the front wall ...
    assert float(td["bc"][1, 1]) == pytest.approx(trap.half_width - trap.thickness / 2)  # ... into the corner
    assert not td["escaped"][:2].any()
    assert float(td["bc"][2, 1]) == pytest.approx(10.0)  # outside the trap, unobstructed


def test_compliant_wall_grades_how_hard_a_pinned_robot_pushes():
    env = PointEnv(2, **point_robot(trap=WIDE, compliance=0.5, **VELOCITY))
    front = env.world.trap.front_x
    td = run(env, [torch.tensor([[1.0, 0.0], [0.5, 0.0]])] * 100)
    assert float(td["fitness"][0]) > float(td["fitness"][1]) > front - 0.1
    assert float(td["fitness"][0]) < front  # still inside the wall: no tunnelling


def test_velocity_robot_escapes_by_a_detour():
    env = PointEnv(1, **point_robot(trap=WIDE, **VELOCITY))
    up = [torch.tensor([[0.0, 1.0]])] * 40
    forward = [torch.tensor([[1.0, 0.0]])] * 60
    td = run(env, up + forward)
    assert bool(td["escaped"][0]) and float(td["fitness"][0]) > env.world.trap.escape_x


@pytest.mark.parametrize("dynamics", ["unicycle", "velocity"])
def test_directional_variant_draws_all_eight_directions_from_episode_seeds(dynamics):
    env = PointEnv(200, **point_robot(max_steps=5, directional=True, dynamics=dynamics))
    td = env.reset(TensorDict({"episode_seed": torch.arange(200)}, batch_size=[200]))
    dirs = td["observation"][:, -2:]
    angles = torch.round(torch.rad2deg(torch.atan2(dirs[:, 1], dirs[:, 0])) % 360).long()
    assert set(angles.tolist()) == {0, 45, 90, 135, 180, 225, 270, 315}
    td["action"] = torch.ones(200, 2)
    nxt = env.step(td)["next"]
    assert torch.allclose(nxt["fitness"], (nxt["bc"] * dirs).sum(1), atol=1e-6)


def test_world_rejects_a_speed_that_could_tunnel_and_unknown_dynamics():
    with pytest.raises(ValueError, match="below the wall thickness"):
        PointWorld(**point_robot(speed=0.5, trap=paper_trap()))
    with pytest.raises(ValueError, match="dynamics='car'; choose one of"):
        PointWorld(**point_robot(dynamics="car"))


def test_partial_reset_restarts_only_the_chosen_robots():
    env = PointEnv(2, **point_robot(max_steps=50))
    drive(env, torch.tensor([0.5, 0.5]), 20)
    before = env._state.pos.clone()
    reset = env.reset(TensorDict({"_reset": torch.tensor([[True], [False]])}, batch_size=[2]))
    assert torch.equal(reset["bc"][0], torch.zeros(2))
    assert torch.equal(env._state.pos[1], before[1]) and float(before[1].norm()) > 1.0
    assert float(env._state.heading[0]) == 0.0 and float(env._state.heading[1]) > 0.4


@pytest.mark.parametrize(
    "env_id, kwargs",
    [
        ("qe/DeceptivePoint-v0", {"trap": paper_trap()}),
        ("qe/DirectionalPoint-v0", {"directional": True}),
    ],
)
def test_gymnasium_env_through_torchrl_matches_the_batched_env(env_id, kwargs):
    keys = ["escaped"] if "trap" in kwargs else []
    info_keys = ["fitness", "bc", *keys]
    policy = {"hidden": [16]}
    batched = env_task(functools.partial(PointEnv, **point_robot(**kwargs)), policy, 350, 4, extra_keys=keys)
    single = env_task(
        functools.partial(make_torchrl_gym_env, env_id=env_id, info_keys=info_keys),
        policy,
        1000,
        1,
        extra_keys=keys,
    )
    ours = env_task(
        functools.partial(make_gym_env, env_id=env_id, info_keys=info_keys), policy, 1000, 4, extra_keys=keys
    )
    params = torch.stack([batched.init_params(torch.Generator().manual_seed(i)) for i in range(6)]) * 3
    jobs = Jobs(6, lambda idx: params[idx], torch.arange(6) * 7919, torch.tensor([True, False] * 3))

    def run(task):
        return assemble([task.evaluate(jobs, LocalWork(6))], 6)

    a, b, c = run(batched), run(single), run(ours)
    assert torch.allclose(a.fitness, b.fitness, atol=1e-4)
    assert torch.allclose(a.bc, b.bc, atol=1e-4)
    assert torch.allclose(b.fitness, c.fitness, atol=1e-6) and torch.allclose(b.bc, c.bc, atol=1e-6)
    assert torch.equal(a.extras["episode_length"], b.extras["episode_length"])
    assert a.obs_totals()[2] == b.obs_totals()[2] == c.obs_totals()[2] == 3 * 350
    assert torch.allclose(a.obs_totals()[0], b.obs_totals()[0], atol=1e-3)
    for key in keys:
        assert torch.equal(a.extras[key], b.extras[key]) and torch.equal(b.extras[key], c.extras[key])


def test_stream_records_only_chosen_episodes_and_refills_slots():
    env = PointEnv(3, **point_robot(max_steps=10, dynamics="velocity"))
    pol = MLPPolicy(3, 2, hidden=(4,), activation="tanh", output_init_scale=1.0)
    record = torch.tensor([True, False, False, True, False, False, True])
    jobs = Jobs(7, lambda idx: torch.zeros(idx.numel(), pol.num_params), torch.arange(7), record)
    out = EpisodeStream(env, pol, jobs, LocalWork(7), torch.zeros(3), torch.ones(3), 5.0, 10).run()
    assert sorted(out.indices.tolist()) == list(range(7))  # 7 jobs through 3 slots
    assert torch.equal(out.extras["episode_length"], torch.full((7,), 10))
    total, _, count = assemble([out], 7).obs_totals()
    assert count == 30 and sorted(out.obs_index.tolist()) == [0, 3, 6]
    t = np.arange(10) / 10
    assert float(total[2]) == pytest.approx(3 * t.sum(), rel=1e-6)


def test_slot_count_changes_nothing_but_speed():
    """Episodes are the same bit for bit whatever the number of robots stepped together."""
    make = functools.partial(PointEnv, **point_robot(trap=paper_trap()))
    tasks = [env_task(make, {"hidden": [8, 8]}, 350, k, extra_keys=["escaped"]) for k in (3, 7, 20)]
    gen = torch.Generator().manual_seed(1)
    params = torch.stack([tasks[0].init_params(gen) * 20 for _ in range(20)])
    jobs = Jobs(20, lambda idx: params[idx], torch.arange(20), torch.zeros(20, dtype=torch.bool))
    a, b, c = (assemble([t.evaluate(jobs, LocalWork(20))], 20) for t in tasks)
    assert float(a.bc.std(0).sum()) > 0.5  # the policies go different ways
    for other in (b, c):
        assert torch.equal(a.fitness, other.fitness) and torch.equal(a.bc, other.bc)
        assert torch.equal(a.extras["escaped"], other.extras["escaped"])
