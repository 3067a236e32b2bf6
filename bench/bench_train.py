"""Benchmark: a training iteration against the ceiling this machine allows it.

Run by hand: ``python bench/bench_train.py [--iterations 4] [--stage 3] [--method harl-ac]
[--vs dr] [--torch-threads N] [--update-threads N] [--repeats 3] [--minibatches K]``
(``--num-envs 4 --rollout-steps 32 --iterations 1 --repeats 1``: a check in seconds that it
runs, whose figures mean little). ``--vs M`` times method M's run too, its rounds alternating
with the first method's in the same process, and prints the two rollouts' overheads and
shares of the ceiling side by side.

It builds the default training run (``TrainConfig()``; for harl-ac, Team B a population of
wind agents, every member of which reads every row in the update, as the crowding penalty
evaluates them: the references below time each member's network on the whole batch), puts it
in the given stage and runs a few real iterations (rollout with sampled actions, GAE, HAPPO
update), timing in the same process:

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
  it (``Trainer.evaluate``), the exposure histograms (``Exposure.record``), the rest; and, on a
  line of its own, the wind actor's share of the first two (its samples, log-probs and means:
  only where it decides, when it holds its actions, ``Trainer.wind_acts``);
  beside ``Trainer.act`` a bare reference of its arithmetic (the actors' MLPs on the same
  (N, obs) inputs, layer functions only, T times), which no rollout can go below;
- the update: HAPPO's factor M (one forward of each updated actor over the whole batch
  after its epochs, ``Actor.log_prob`` with ``normalized=True``), the gradient clipping,
  the normalisers' statistics (``RunningNorm.update``) and the rest.

Last, the ceiling the algorithm itself sets: ``t_ref`` counts the networks' forward,
backward and Adam step only, but HAPPO's maths asks for more arithmetic than that (input
normalisation, tanh, the Gaussian's log-probabilities, ratios, clipping, entropy, M, the
value clip, gradient clipping; the noise of every sampled action). ``reference_rollout`` and
``reference_happo`` time that arithmetic written straight, on tensors of the same shapes,
and the bench prints the loop's share of ``1 / (t_env + both)`` (what is left of the gap is
the kit's loop around the maths) and the share of the first ceiling that a loop doing that
arithmetic and nothing else would reach.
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
import networks  # noqa: E402
import population  # noqa: E402
import train  # noqa: E402
from curriculum import get_stage  # noqa: E402
from happo import HAPPOConfig  # noqa: E402


def best_time(once, repeats):
    """The least of ``repeats`` timings of ``once()``, in seconds."""
    best = float("inf")
    for _ in range(repeats):
        t0 = time.perf_counter()
        once()
        best = min(best, time.perf_counter() - t0)
    return best


def plain_mlp(n_in, hidden, n_out):
    layers, last = [], n_in
    for h in hidden:
        layers += [nn.Linear(last, h), nn.ReLU()]
        last = h
    return nn.Sequential(*layers, nn.Linear(last, n_out))


def reference_update(shapes, hp, repeats=1):
    """Seconds of a bare forward + backward + Adam step per minibatch for every network of
    ``shapes`` (name -> (in, out, samples per update)), ``hp.epochs`` x
    ``hp.num_minibatches`` times (``hp``: the run's HAPPOConfig)."""
    nets = {}
    for name, (n_in, n_out, samples) in shapes.items():
        batch = max(1, samples // hp.num_minibatches)
        net = plain_mlp(n_in, hp.hidden, n_out)
        nets[name] = (net, torch.optim.Adam(net.parameters(), lr=hp.actor_lr, eps=1e-5),
                      torch.randn(batch, n_in))

    def once():
        for net, opt, x in nets.values():
            for _ in range(hp.epochs * hp.num_minibatches):
                opt.zero_grad()
                net(x).pow(2).mean().backward()
                opt.step()
    return best_time(once, repeats)


def reference_happo(shapes, hp, repeats=1, seed=0):
    """Seconds of HAPPO's own arithmetic for the networks of ``shapes`` (as
    ``reference_update``), written straight, without the kit's loop around it: per minibatch
    of a random permutation, an actor's tanh-Gaussian log-probability, probability ratio,
    clipped surrogate weighted by M (``happo.ppo_clip_objective``) and entropy bonus, backward,
    gradient clipping and Adam; after its epochs one no-grad forward over the whole batch for
    M; a critic's clipped value loss (``happo.value_loss``), backward, clipping and Adam. What
    the update cannot go below while its maths stays Appendix B's (``reference_update`` leaves
    out everything but the networks)."""
    gen = torch.Generator().manual_seed(seed)
    nets = {}
    for name, (n_in, n_out, samples) in shapes.items():
        net = plain_mlp(n_in, hp.hidden, n_out)
        log_std = nn.Parameter(torch.full((n_out,), hp.init_log_std))
        params = list(net.parameters()) + ([] if name.startswith("critic") else [log_std])
        data = [torch.randn(samples, n_in), torch.randn(samples, n_out).clamp(-1, 1), torch.randn(samples),
                torch.randn(samples)]  # inputs; actions (critics: targets); old log-prob (old value); advantage
        nets[name] = (net, log_std, params, torch.optim.Adam(params, lr=hp.actor_lr, eps=1e-5, foreach=True), data)

    def once():
        for name, (net, log_std, params, opt, (x, a, old, adv)) in nets.items():
            critic, factor = name.startswith("critic"), torch.ones(x.shape[0])
            for _ in range(hp.epochs):
                for idx in torch.chunk(torch.randperm(x.shape[0], generator=gen), hp.num_minibatches):
                    if critic:  # the kit's loss functions, the loop around them written straight
                        loss = happo.value_loss(net(x[idx]).squeeze(-1), old[idx], a[idx, 0], hp.clip)
                    else:
                        d = torch.distributions.Normal(torch.tanh(net(x[idx])), log_std.exp(), validate_args=False)
                        surr = happo.ppo_clip_objective(d.log_prob(a[idx]).sum(-1), old[idx], adv[idx], hp.clip,
                                                        factor[idx])
                        loss = -(surr + hp.entropy_coef * d.entropy().sum(-1).mean())
                    opt.zero_grad()
                    loss.backward()
                    nn.utils.clip_grad_norm_(params, hp.max_grad_norm)
                    opt.step()
            if not critic:
                with torch.no_grad():
                    d = torch.distributions.Normal(torch.tanh(net(x)), log_std.exp(), validate_args=False)
                    factor = factor * torch.exp(d.log_prob(a).sum(-1) - old)
    return best_time(once, repeats)


def gaussians(actor):
    """(normalise, [(mean_net, log_std), ...]) of a Gaussian actor: the function that makes its
    networks' input from a raw (B, obs) one, and the Gaussian heads it samples from: its own,
    or each member's of a population (``population.PopulationActor``, every member on every row)."""
    if isinstance(actor, population.PopulationActor):
        return (lambda x: actor.split(x)[0]), [(m.mean_net, m.log_std) for m in actor.members]
    return actor.inputs, [(actor.mean_net, actor.log_std)]


def trained_shapes(trainer, stage, samples):
    """name -> (input, output, samples per update) of every network the update trains in
    ``stage`` (a population's members as ``wind[j]``); ``samples``: team -> its mean samples
    per update (Team B's decisions when the wind holds its actions, decisions.py)."""
    cfg, s = trainer.cfg, get_stage(stage)
    shapes = {}
    for k, team in trainer.teams.items():
        if k == "B" and not s.adversary:
            continue
        for a, actor in team.actors.items():
            if s.arm_frozen and a != "drone":
                continue
            heads = gaussians(actor)[1]
            for j, (net, log_std) in enumerate(heads):
                shapes[a if len(heads) == 1 else f"{a}[{j}]"] = (net[0].in_features, log_std.numel(), samples[k])
        shapes[f"critic_{k}"] = (config.critic_dims(cfg.critic_sees_clock, trainer.members)[k], 1, samples[k])
    return shapes


WIND_CALLS = ("sample", "sample_rows", "log_prob", "mean")  # the wind actor's methods the rollout calls


def one_round(args, method):
    hp = HAPPOConfig() if args.minibatches is None else HAPPOConfig(num_minibatches=args.minibatches)
    cfg = config.TrainConfig(method=method, out=tempfile.mkdtemp(), torch_threads=args.torch_threads,
                             update_threads=args.update_threads or args.torch_threads, team_a_happo=hp,
                             num_envs=args.num_envs, rollout_steps=args.rollout_steps)
    trainer = train.Trainer(cfg)
    trainer.stage = args.stage
    obs = trainer.env.set_stage(args.stage)
    parts = Parts()
    wind = trainer.teams["B"].actors["wind"] if "B" in trainer.teams else None
    with contextlib.ExitStack() as stack:
        for attr in WIND_CALLS if wind is not None else ():
            stack.enter_context(parts.timing(wind, attr, "wind"))
        t_roll, t_upd, samples = timed_iterations(args, trainer, parts)
    trainer.env.close()
    inputs = config.actor_inputs(trainer.last_obs, cfg.drone_sees_ee_velocity, trainer.members)
    t_act_ref = reference_inference(trainer, inputs, cfg.rollout_steps)
    t_roll_alg = reference_rollout(trainer, inputs, cfg.rollout_steps)
    torch.set_num_threads(cfg.update_threads)
    shapes = trained_shapes(trainer, args.stage, {k: int(np.mean(v)) for k, v in samples.items()})
    t_ref = reference_update(shapes, cfg.team_a_happo, repeats=3)
    t_upd_alg = reference_happo(shapes, cfg.team_a_happo, repeats=3)
    part = parts.means()
    return cfg, np.mean(t_roll), np.mean(t_upd), part["env"], t_ref, part, t_act_ref, t_roll_alg, t_upd_alg


def timed_iterations(args, trainer, parts):
    """``args.iterations`` timed iterations after one that warms up; (rollout s, update s,
    samples per update of each team), each a list over the iterations."""
    cfg = trainer.cfg
    obs = trainer.env.set_stage(args.stage)
    with parts.timing(trainer.env, "step", "env"), parts.timing(trainer, "act", "act"), \
            parts.timing(trainer, "evaluate", "evaluate"), parts.timing(trainer.exposure, "record", "exposure"), \
            parts.timing(nn.utils, "clip_grad_norm_", "grad clip"), \
            parts.timing(networks.RunningNorm, "update", "normalisers"), \
            parts.timing(networks.Actor, "log_prob", "factor M", when=lambda *a, normalized=False: normalized):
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
    trainer.last_obs = obs
    trainer.wind_share = float(np.mean(batch["acts"])) if trainer.holds else 1.0  # the rows the wind runs on
    return t_roll, t_upd, samples


class Parts:
    """Seconds per iteration spent in named functions of the loop, timed by wrapping them."""

    def __init__(self):
        self.now, self.kept, self.active = {}, [], set()

    @contextlib.contextmanager
    def timing(self, owner, attr, name, when=None):
        """Wrap ``owner.attr`` for the block; count only calls where ``when(*args, **kw)``, and
        only the outermost of nested calls of one name (a wrapped method calling another)."""
        original = getattr(owner, attr)

        def timed(*args, **kwargs):
            if name in self.active:
                return original(*args, **kwargs)
            self.active.add(name)
            t0 = time.perf_counter()
            try:
                out = original(*args, **kwargs)
            finally:
                self.active.discard(name)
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


def share_of_rows(trainer, team, x):
    """The rows of a step's (N, obs) input ``x`` that team ``team``'s actors run on: all of them,
    or for a wind that holds its actions the share it decided at in the timed rollouts (at least
    one row)."""
    if team not in trainer.holds:
        return x
    return x[:max(1, round(trainer.wind_share * len(x)))]


def reference_inference(trainer, inputs, steps, repeats=3):
    """Seconds of the rollout's per-step actor arithmetic alone: every actor's MLP (each
    member's of a population) on its (N, obs) input, layer functions only, in inference mode,
    ``steps`` times (the best of ``repeats``)."""
    nets = []
    for k, team in trainer.teams.items():
        for a, actor in team.actors.items():
            normalise, heads = gaussians(actor)
            x = normalise(torch.as_tensor(share_of_rows(trainer, k, inputs[a]), dtype=torch.float32)).detach()
            nets += [(x, net) for net, _ in heads]
    def once():
        for _ in range(steps):
            for x, net in nets:
                networks.run_mlp(net, x)
    with torch.inference_mode():
        return best_time(once, repeats)


def reference_rollout(trainer, inputs, steps, repeats=3):
    """Seconds of the rollout's own arithmetic beyond the env steps: ``steps`` times every
    actor's sampled action from its (N, obs) input (feature normalisation, MLP, tanh, mean +
    std * noise), then, over the T * N samples at once, every actor's log-probability and
    every critic's value of its normalised input (the best of ``repeats``)."""
    actors = [(torch.as_tensor(share_of_rows(trainer, k, inputs[a]), dtype=torch.float32), *gaussians(actor))
              for k, team in trainer.teams.items() for a, actor in team.actors.items()]
    cdims = config.critic_dims(trainer.cfg.critic_sees_clock, trainer.members)
    n = steps * len(inputs["drone"])
    flat = [(x.repeat(steps, 1), torch.randn(steps * len(x), heads[0][1].numel()), normalise, heads)  # (T * R, ...)
            for x, normalise, heads in actors]
    critics = [(torch.randn(n, cdims[k]), team.critic) for k, team in trainer.teams.items()]

    def once():
        for _ in range(steps):
            for x, normalise, heads in actors:
                z = normalise(x)
                for net, log_std in heads:
                    m = torch.tanh(networks.run_mlp(net, z))
                    m + log_std.exp() * torch.randn_like(m)
        for x, a, normalise, heads in flat:
            z = normalise(x)
            for net, log_std in heads:
                m = torch.tanh(networks.run_mlp(net, z))
                torch.distributions.Normal(m, log_std.exp(), validate_args=False).log_prob(a).sum(-1)
        for x, critic in critics:
            networks.run_mlp(critic.net, critic.obs_norm.normalize(x))
    with torch.inference_mode():
        return best_time(once, repeats)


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
    parser.add_argument("--num-envs", type=int, default=config.TrainConfig.num_envs,
                        help=f"scenes of the run (default {config.TrainConfig.num_envs}, the default config's)")
    parser.add_argument("--rollout-steps", type=int, default=config.TrainConfig.rollout_steps,
                        help=f"control steps per env per iteration (default {config.TrainConfig.rollout_steps}, the "
                             "default config's; at least the wind's decision steps for harl-ac)")
    parser.add_argument("--vs", default=None, choices=ce.METHODS, metavar="METHOD",
                        help="also time METHOD's run, its rounds alternating with --method's in this process, "
                             f"and compare the two ({', '.join(ce.METHODS)})")
    parser.add_argument("--wind-floor", action="store_true",
                        help="a floor, not a kit: the wind population's per-step actor replaced by one that draws its "
                             "noise and returns zeros (what a wind that computed nothing between env steps costs)")
    args = parser.parse_args()
    if args.wind_floor:
        population.PopulationActor.sample_rows = wind_floor
    methods = [args.method] + ([args.vs] if args.vs else [])
    rounds = {m: [] for m in methods}
    for _ in range(args.repeats):  # alternating: both methods see the machine's same moments
        for m in methods:
            rounds[m].append(one_round(args, m))
    figures = {m: report(args, r) for m, r in rounds.items()}
    if args.vs:
        (a, fa), (b, fb) = figures.items()
        print(f"{a} against {b}, in this process: rollout overhead {fa['overhead']:.1%} against {fb['overhead']:.1%} "
              f"({fa['overhead'] / fb['overhead']:.2f}x), share of the ceiling {fa['share']:.1%} against "
              f"{fb['share']:.1%} ({(fa['share'] - fb['share']) * 100:+.1f} points)")


def wind_floor(actor, obs, rows, deterministic=False):
    """``PopulationActor.sample_rows`` computing nothing: the members' noise drawn as the kit draws
    it (so the random stream is the same), zeros for the rows' actions (``--wind-floor``)."""
    act = actor.members[0].log_std.numel()
    if not deterministic:
        population.member_noise(actor.k, obs.shape[0], act)
    return torch.zeros(len(rows), act)


def report(args, rounds):
    """Print one method's figures (medians over its rounds); returns its overhead and share."""
    cfg = rounds[0][0]
    roll, upd, env, ref, act_ref, roll_alg, upd_alg = (float(np.median([r[k] for r in rounds]))
                                                       for k in (1, 2, 3, 4, 6, 7, 8))
    part = {n: float(np.median([r[5].get(n, 0.0) for r in rounds])) for n in {n for r in rounds for n in r[5]}}
    n = cfg.steps_per_iter
    print(f"config: {cfg.num_envs} envs x {cfg.rollout_steps} steps = {n} samples per iteration, "
          f"{cfg.team_a_happo.epochs} epochs x {cfg.team_a_happo.num_minibatches} minibatches; method {cfg.method}, "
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
    wind = part.get("wind", 0.0)
    print(f"the wind actor in the rollout (its samples, log-probs, means): {wind * 1e3:.0f} ms/iter, "
          f"{wind / (roll - env):.1%} of the rollout beyond its env steps" if roll > env else
          f"the wind actor in the rollout: {wind * 1e3:.0f} ms/iter")
    update_parts = [("factor M", "factor M forward"), ("grad clip", "gradient clipping"), ("normalisers", "normalisers")]
    rest = upd - sum(part.get(n, 0.0) for n, _ in update_parts)
    print("update, ms/iter: " + ", ".join(f"{label} {part.get(n, 0.0) * 1e3:.0f}" for n, label in update_parts)
          + f", the rest (epochs' forward, backward, Adam; GAE) {rest * 1e3:.0f} against the reference's {ref * 1e3:.0f}")
    print(f"HAPPO's own arithmetic (reference_rollout, reference_happo): the rollout's beyond its env steps "
          f"{roll_alg * 1e3:.0f} ms, the update's {upd_alg * 1e3:.0f} ms (update / it {upd / upd_alg:.2f}); "
          f"the loop's share of the ceiling they set, 1 / (t_env + both), {(env + roll_alg + upd_alg) / (roll + upd):6.1%}; "
          f"a loop doing that arithmetic and nothing else would be at {(env + ref) / (env + roll_alg + upd_alg):6.1%} "
          "of the first ceiling")
    for k, (_, r, u, e, f, _, a, _, _) in enumerate(rounds):
        print(f"  round {k}: rollout {r * 1e3:.0f} (env {e * 1e3:.0f}, actors' arithmetic {a * 1e3:.0f}) "
              f"update {u * 1e3:.0f} (ref {f * 1e3:.0f}) ms")
    return {"overhead": roll / env - 1, "share": (env + ref) / (roll + upd)}


if __name__ == "__main__":
    main()
