"""Benchmark: a training iteration against the ceiling this machine allows it.

Run by hand: ``python bench/bench_train.py [--iterations 4] [--stage 3] [--method harl-ac]
[--torch-threads N] [--update-threads N] [--repeats 3] [--minibatches K]``.

It builds the default training run (``TrainConfig()``), puts it in the given stage and runs a
few real iterations (rollout with sampled actions, GAE, HAPPO update), timing in the same
process:

- ``t_env``: the env steps alone, inside those rollouts (``CatchEnv.step`` timed where the
  rollout calls it, with the rollout's own actions, as every part below is: ``Parts``);
- ``t_ref``: a bare torch reference for the update: for every network the update trains (the
  same shapes, the same number of epochs x minibatches of the same size), one forward,
  backward and Adam step of a squared-output loss, with nothing else around it;
- the ceiling of the loop on these threads, ``1 / (t_env + t_ref)`` per sample: an iteration
  cannot take less than its env steps plus its network arithmetic.

It prints the loop's share of that ceiling, the rollout's overhead over its env steps
(``t_rollout / t_env - 1``) and the update's time over its reference (``t_update / t_ref``).
Each figure is the median over ``--repeats`` rounds, each round a fresh set of iterations.

Then where the time beyond the ceiling goes, timed where the loop calls it:

- the rollout: the per-step actions (``Trainer.act``), the batched log-probs and values after
  it (``Trainer.evaluate``), the exposure histograms (``Exposure.record``), the rest;
  beside ``Trainer.act`` a bare reference of its arithmetic (the actors' MLPs on the same
  (N, obs) inputs, layer functions only, T times), which no rollout can go below;
- the update: HAPPO's factor M (one forward of each updated actor over the whole batch
  after its epochs, ``Actor.log_prob`` with ``normalized=True``), the gradient clipping,
  the normalisers' statistics (``RunningNorm.update``) and the rest.
"""

import argparse
import contextlib
import os
import sys
import tempfile
import time

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
import openmp  # noqa: E402, F401  (before torch: OpenMP's threads wait passively, as in `train`)
import numpy as np  # noqa: E402
import torch  # noqa: E402
from torch import nn  # noqa: E402

import catch_env as ce  # noqa: E402
import config  # noqa: E402
import happo  # noqa: E402
import train  # noqa: E402
from curriculum import get_stage  # noqa: E402
from happo import HAPPOConfig  # noqa: E402


def reference_update(shapes, hp, repeats=1):
    """Seconds of a bare forward + backward + Adam step per minibatch for every network of
    ``shapes`` (name -> (in, out, samples per update)), ``hp.epochs`` x
    ``hp.num_minibatches`` times (``hp``: the run's HAPPOConfig)."""
    nets = {}
    for name, (n_in, n_out, samples) in shapes.items():
        batch = max(1, samples // hp.num_minibatches)
        layers, last = [], n_in
        for h in hp.hidden:
            layers += [nn.Linear(last, h), nn.ReLU()]
            last = h
        net = nn.Sequential(*layers, nn.Linear(last, n_out))
        nets[name] = (net, torch.optim.Adam(net.parameters(), lr=hp.actor_lr, eps=1e-5),
                      torch.randn(batch, n_in))
    best = float("inf")
    for _ in range(repeats):
        t0 = time.perf_counter()
        for net, opt, x in nets.values():
            for _ in range(hp.epochs * hp.num_minibatches):
                opt.zero_grad()
                net(x).pow(2).mean().backward()
                opt.step()
        best = min(best, time.perf_counter() - t0)
    return best


def trained_shapes(trainer, stage, samples):
    """name -> (input, output, samples per update) of every network the update trains in
    ``stage``; ``samples``: team -> its mean samples per update (Team B's decisions when the
    wind holds its actions, decisions.py)."""
    cfg, s = trainer.cfg, get_stage(stage)
    shapes = {}
    for k, team in trainer.teams.items():
        if k == "B" and not s.adversary:
            continue
        for a, actor in team.actors.items():
            if s.arm_frozen and a != "drone":
                continue
            shapes[a] = (actor.obs_norm.mean.numel(), actor.log_std.numel(), samples[k])
        shapes[f"critic_{k}"] = (config.critic_dims(cfg.critic_sees_clock)[k], 1, samples[k])
    return shapes


def one_round(args):
    hp = HAPPOConfig() if args.minibatches is None else HAPPOConfig(num_minibatches=args.minibatches)
    cfg = config.TrainConfig(method=args.method, out=tempfile.mkdtemp(), torch_threads=args.torch_threads,
                             update_threads=args.update_threads or args.torch_threads, happo=hp)
    trainer = train.Trainer(cfg)
    trainer.stage = args.stage
    obs = trainer.env.set_stage(args.stage)
    parts = Parts()
    with parts.timing(trainer.env, "step", "env"), parts.timing(trainer, "act", "act"), \
            parts.timing(trainer, "evaluate", "evaluate"), parts.timing(trainer.exposure, "record", "exposure"), \
            parts.timing(nn.utils, "clip_grad_norm_", "grad clip"), \
            parts.timing(happo.RunningNorm, "update", "normalisers"), \
            parts.timing(happo.Actor, "log_prob", "factor M", when=lambda *a, normalized=False: normalized):
        t_roll, t_upd, samples = [], [], {k: [] for k in trainer.teams}
        for k in range(args.iterations + 1):
            parts.reset()
            t0 = time.perf_counter()
            batch, _, obs = trainer.rollout(obs)
            t1 = time.perf_counter()
            trainer.update(batch)
            t2 = time.perf_counter()
            if k:  # the first iteration warms up
                t_roll.append(t1 - t0)
                t_upd.append(t2 - t1)
                parts.keep()
                for team in trainer.teams:
                    learn = batch["learn"].get(team)
                    samples[team].append(cfg.steps_per_iter if learn is None else int(learn.sum()))
    trainer.env.close()
    t_act_ref = reference_inference(trainer, config.actor_inputs(obs, cfg.drone_sees_ee_velocity), cfg.rollout_steps)
    torch.set_num_threads(cfg.update_threads)
    mean_samples = {k: int(np.mean(v)) for k, v in samples.items()}
    t_ref = reference_update(trained_shapes(trainer, args.stage, mean_samples), cfg.happo, repeats=3)
    part = parts.means()
    return cfg, np.mean(t_roll), np.mean(t_upd), part["env"], t_ref, part, t_act_ref


class Parts:
    """Seconds per iteration spent in named functions of the loop, timed by wrapping them."""

    def __init__(self):
        self.now, self.kept = {}, []

    @contextlib.contextmanager
    def timing(self, owner, attr, name, when=None):
        """Wrap ``owner.attr`` for the block; count only calls where ``when(*args, **kw)``."""
        original = getattr(owner, attr)

        def timed(*args, **kwargs):
            t0 = time.perf_counter()
            out = original(*args, **kwargs)
            if when is None or when(*args, **kwargs):
                self.now[name] = self.now.get(name, 0.0) + time.perf_counter() - t0
            return out

        setattr(owner, attr, timed)
        try:
            yield
        finally:
            setattr(owner, attr, original)

    def reset(self):
        self.now = {}

    def keep(self):
        self.kept.append(self.now)

    def means(self):
        names = {n for k in self.kept for n in k}
        return {n: float(np.mean([k.get(n, 0.0) for k in self.kept])) for n in names}


def reference_inference(trainer, inputs, steps, repeats=3):
    """Seconds of the rollout's per-step actor arithmetic alone: every actor's MLP on its
    (N, obs) input, layer functions only, in inference mode, ``steps`` times (the best of
    ``repeats``)."""
    nets = [(torch.as_tensor(inputs[a], dtype=torch.float32), actor.mean_net)
            for team in trainer.teams.values() for a, actor in team.actors.items()]
    best = float("inf")
    with torch.inference_mode():
        for _ in range(repeats):
            t0 = time.perf_counter()
            for _ in range(steps):
                for x, net in nets:
                    happo.run_mlp(net, x)
            best = min(best, time.perf_counter() - t0)
    return best


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--iterations", type=int, default=4, help="timed training iterations per round")
    parser.add_argument("--stage", type=int, default=3, choices=range(4), help="curriculum stage to train in")
    parser.add_argument("--method", default="harl-ac", choices=ce.METHODS, help="training method")
    parser.add_argument("--torch-threads", type=int, default=1, help="torch threads of the run (default 1)")
    parser.add_argument("--update-threads", type=int, default=None, help="torch threads of the update "
                        "(default: --torch-threads); the reference runs on the same number")
    parser.add_argument("--repeats", type=int, default=3, help="rounds; each figure is their median")
    parser.add_argument("--minibatches", type=int, default=None,
                        help="minibatches per PPO epoch (default: the default HAPPOConfig's)")
    args = parser.parse_args()
    rounds = [one_round(args) for _ in range(args.repeats)]
    cfg = rounds[0][0]
    roll, upd, env, ref, act_ref = (float(np.median([r[k] for r in rounds])) for k in (1, 2, 3, 4, 6))
    part = {n: float(np.median([r[5].get(n, 0.0) for r in rounds])) for n in rounds[0][5]}
    n = cfg.steps_per_iter
    print(f"default config: {cfg.num_envs} envs x {cfg.rollout_steps} steps = {n} samples per iteration, "
          f"{cfg.happo.epochs} epochs x {cfg.happo.num_minibatches} minibatches; method {cfg.method}, "
          f"stage {args.stage}, torch threads {cfg.torch_threads} (update {cfg.update_threads}); median of {args.repeats} rounds of "
          f"{args.iterations} iterations")
    print(f"rollout  {roll * 1e3:7.0f} ms/iter   env steps alone {env * 1e3:6.0f} ms   "
          f"overhead {roll / env - 1:6.1%} of the env steps")
    print(f"update   {upd * 1e3:7.0f} ms/iter   bare torch ref  {ref * 1e3:6.0f} ms   "
          f"update / ref {upd / ref:5.2f}")
    print(f"loop     {n / (roll + upd):7,.0f} env-steps/s   ceiling 1 / (t_env + t_ref) {n / (env + ref):7,.0f}   "
          f"share of the ceiling {(env + ref) / (roll + upd):6.1%}")
    rollout_parts = [("act", "per-step actions"), ("evaluate", "log-probs, values"), ("exposure", "exposure")]
    rest = roll - env - sum(part.get(n, 0.0) for n, _ in rollout_parts)
    print("rollout beyond its env steps, ms/iter: " + ", ".join(
        f"{label} {part.get(n, 0.0) * 1e3:.0f}" for n, label in rollout_parts)
        + f", rest {rest * 1e3:.0f}; the actors' bare arithmetic alone {act_ref * 1e3:.0f}")
    update_parts = [("factor M", "factor M forward"), ("grad clip", "gradient clipping"), ("normalisers", "normalisers")]
    rest = upd - sum(part.get(n, 0.0) for n, _ in update_parts)
    print("update, ms/iter: " + ", ".join(f"{label} {part.get(n, 0.0) * 1e3:.0f}" for n, label in update_parts)
          + f", the rest (epochs' forward, backward, Adam; GAE) {rest * 1e3:.0f} against the reference's {ref * 1e3:.0f}")
    for k, (_, r, u, e, f, _, a) in enumerate(rounds):
        print(f"  round {k}: rollout {r * 1e3:.0f} (env {e * 1e3:.0f}, actors' arithmetic {a * 1e3:.0f}) "
              f"update {u * 1e3:.0f} (ref {f * 1e3:.0f}) ms")


if __name__ == "__main__":
    main()
