"""`python -m mjvar.ivscan`: IV and SNR around a controller as a function of the amplitude of one
variation, a range finder (like a learning-rate finder) showing where variation starts to drown
the ES's ranking.

Around the controller's parameters θ the ES's own population is drawn (OpenAI-ES mirrored pairs
θ ± σε, `pop_size` individuals, σ `sigma`: by default the run's `es.pop_size` and `es.sigma`);
it is evaluated twice, each pair on shared episode seeds, on independent variations, exactly as
training measures IV every generation, and IV = (1/s) Σ|r1 − r2|/(s − 1) and SNR =
(0.333 − IV)/0.333 are computed (mjvar.iv). That is done at every amplitude of the grid of one
variation (`variation`, a name of mjvar.variations.VARIATIONS; `grid`, by default that
variation's own), `repeats` times per amplitude, with the other variations at the controller's
own levels (`others=own`) or off (`others=off`), all on the `fixed` schedule. Repeat r uses the
ES's r-th population from `seed` and the episode seeds of (seed, r) at every amplitude (common
random numbers), so the curve's differences are the amplitude's alone, and the same command
gives the same bytes.

    python -m mjvar.ivscan run=<run dir>                                  # action noise, run's σ and population
    python -m mjvar.ivscan run=DIR variation=init repeats=10
    python -m mjvar.ivscan controller=best.npz grid=[0,0.1,0.3,0.6] pop_size=40 sigma=0.02
    python -m mjvar.ivscan -m run=DIR variation=init,action               # one scan per variation

Writes `out` (default `<run>/ivscan_<variation>.json`, or `<controller dir>/<stem>_ivscan_
<variation>.json`) and, with `figure=true`, the figure beside it (`.png`): IV and SNR against
the amplitude, mean ± standard deviation over the repeats and every repeat as a dot, with the
chance level marked: IV = (s + 1)/(3s) for population s (the expectation of IV for two
independent random rankings) and the SNR of that IV. JSON fields: docs/reference/formats.md ("ivscan JSON").

Bad input (neither or both of run/controller, a missing or damaged controller, an unknown
variation, an amplitude its variation does not allow, an odd population, σ ≤ 0, an out path
that cannot be written) is one line naming it, exit status 2, before any episode runs.
"""
from __future__ import annotations

import dataclasses
import json
import math
import pathlib
import time
from typing import List, Optional, Sequence

import numpy as np

from mjvar.apps.cli import about_of, check_writable_file, hydra_app
from mjvar.settings import UsageError, check_values, key
from mjvar.iv import impact_of_variations, snr
from mjvar.variations import SEED_HIGH, VARIATIONS, NoiseConfig, variation, with_amplitude

FORMAT = "mjvar-ivscan-1"
OTHERS = ("own", "off")
IVSCAN_STREAM = 0x5343   # "SC": the key of the scan's episode-seed generators


def chance_iv(s: int) -> float:
    """The expected IV of two independent uniformly random rankings of s individuals:
    E|r1 − r2| = (s² − 1)/(3s) for two independent uniform positions, divided by s − 1."""
    return (s + 1) / (3 * s)


@dataclasses.dataclass
class IvscanConfig:
    """The command line (`python -m mjvar.ivscan --help`)."""
    run: Optional[str] = key(None, "run directory: scan around its best.npz, with its es.pop_size, es.sigma, "
                                   "es.episodes")
    controller: Optional[str] = key(None, "controller file to scan around instead of run=, or zoo:NAME "
                                          "(a pretrained controller, mjvar.zoo)")
    variation: str = key("action", "the variation whose amplitude is scanned", choices=tuple(VARIATIONS))
    grid: List[float] = key([], "amplitudes ([] = the variation's own grid, mjvar.variations.VARIATIONS)")
    repeats: int = key(5, "measurements per amplitude (each its own population and episode seeds)", ge=1)
    pop_size: Optional[int] = key(None, "population (null: the run's es.pop_size, else the task's paper one)",
                                  ge=2, even=True, why="mirrored pairs")
    sigma: Optional[float] = key(None, "perturbation std (null: the run's es.sigma, else conf/config.yaml's)",
                                 ge=0)
    episodes: Optional[int] = key(None, "episodes per fitness (null: the run's es.episodes, else 1)", ge=1)
    others: str = key("own", "the other variations: own (the controller's levels) or off (0)", choices=OTHERS)
    seed: int = key(0, "seeds the populations and the episode seeds", ge=0)
    workers: int = key(0, "physics threads (0 = all cores)", ge=0)
    out: Optional[str] = key(None, "JSON path (null: <run>/ivscan_<variation>.json or "
                                   "<controller dir>/<stem>_ivscan_<variation>.json; zoo:NAME: "
                                   "./zoo_NAME_ivscan_<variation>.json); the figure beside it")
    figure: bool = key(True, "also write the figure (<out stem>.png)")

    def __post_init__(self):
        check_values(self)


ABOUT = about_of("mjvar.ivscan", __doc__)


@dataclasses.dataclass
class Plan:
    """A checked command line: the controller, the scan's settings, where it goes."""
    cfg: IvscanConfig
    controller: object
    source: dict
    grid: List[float]
    pop_size: int
    sigma: float
    episodes: int
    base: NoiseConfig
    out: pathlib.Path


def _conf_es() -> dict:
    """conf/config.yaml's `es` section (the defaults of a controller without a run)."""
    from omegaconf import OmegaConf
    from mjvar.resources import resource
    return OmegaConf.to_container(OmegaConf.load(resource("conf") / "config.yaml"))["es"]


def _load(cfg: IvscanConfig):
    """(controller, source, run config or None); UsageError naming what is wrong."""
    from mjvar.config import TrainConfig
    from mjvar.evaluation.protocol import check_run
    from mjvar.store import checkpoint as ckpt
    if (cfg.run is None) == (cfg.controller is None):
        raise UsageError("give exactly one of run=DIR (a run directory with best.npz) or controller=FILE")
    if cfg.run is not None:
        run_dir = pathlib.Path(cfg.run).expanduser()
        controller = check_run(run_dir)
        run_cfg = None
        if (run_dir / "run.json").is_file():
            try:
                from mjvar.store.fileio import read_json
                run_cfg = TrainConfig.from_dict(read_json(run_dir / "run.json"))
            except ValueError as e:
                raise UsageError(f"{run_dir / 'run.json'}: {' '.join(str(e).split())}") from None
        return controller, {"run": str(run_dir), "controller": str(run_dir / "best.npz")}, run_cfg
    from mjvar.zoo import controller_file
    path = controller_file(cfg.controller)
    if not path.is_file():
        raise UsageError(f"controller file {path} does not exist")
    try:
        controller = ckpt.load_controller(path)
    except Exception as e:   # a damaged file can fail anywhere inside the reader
        raise UsageError(" ".join(str(e).split()) or f"controller file {path} is unreadable") from None
    return controller, {"run": None, "controller": str(path)}, None


def _grid(cfg: IvscanConfig, base: NoiseConfig) -> List[float]:
    kind = variation(cfg.variation)
    grid = [float(a) for a in (cfg.grid or kind.default_grid(base.body_dist))]
    shown = "[" + ",".join(f"{a:g}" for a in grid) + "]"
    for a in grid:
        if not math.isfinite(a) or not kind.allows(a, base.body_dist):
            raise UsageError(f"grid={shown} holds {a:g}: amplitudes of {cfg.variation} must be numbers in "
                             f"{kind.interval(base.body_dist)} ({kind.why(base.body_dist)})")
        try:
            with_amplitude(base, cfg.variation, a)
        except ValueError as e:
            raise UsageError(f"grid={shown} holds {a:g}, which {cfg.variation} does not allow: {e}") from None
    if len(set(grid)) != len(grid) or len(grid) < 2:
        raise UsageError(f"grid={shown} is not allowed: it must hold at least 2 distinct amplitudes")
    return sorted(grid)


def _base_noise(controller, cfg: IvscanConfig) -> NoiseConfig:
    """The variations every point runs with but the scanned one: the controller's own or
    none, on the fixed schedule."""
    base = dataclasses.replace(controller.noise, schedule="fixed")
    if cfg.others == "off":
        for name in VARIATIONS:
            if name != cfg.variation:
                base = with_amplitude(base, name, 0.0)
    return base


def plan(cfg: IvscanConfig) -> Plan:
    """Every check of a job, before any episode runs; UsageError naming the first bad input."""
    controller, source, run_cfg = _load(cfg)
    conf = _conf_es()
    if cfg.pop_size is not None:
        pop_size = cfg.pop_size
    elif run_cfg is not None:
        pop_size = run_cfg.es.pop_size
    else:
        from mjvar.config import paper_task
        pop_size = paper_task(controller.task).pop_size
    sigma = cfg.sigma if cfg.sigma is not None else (run_cfg.es.sigma if run_cfg is not None else conf["sigma"])
    if not sigma > 0:
        raise UsageError(f"sigma={sigma!r} is not allowed: it must be a finite number > 0")
    episodes = cfg.episodes or (run_cfg.es.episodes if run_cfg is not None else conf["episodes"])
    base = _base_noise(controller, cfg)
    grid = _grid(cfg, base)
    if cfg.out is not None:
        out = pathlib.Path(cfg.out).expanduser()
        if out.suffix.lower() != ".json":
            raise UsageError(f"out={cfg.out} is not allowed: it must end in .json (the figure goes beside it)")
        check_writable_file(out, "out")
    else:
        from mjvar.zoo import output_place
        if source["run"] is not None:
            out = pathlib.Path(source["controller"]).parent / f"ivscan_{cfg.variation}.json"
        else:   # beside the controller file; zoo:NAME: ./zoo_NAME_ivscan_<variation>.json
            folder, stem = output_place(cfg.controller)
            out = folder / f"{stem}_ivscan_{cfg.variation}.json"
        check_writable_file(out, "out")
    return Plan(cfg, controller, source, grid, int(pop_size), float(sigma), int(episodes), base, out)


# -- the scan ----------------------------------------------------------------------------------------
def populations(controller, pop_size: int, sigma: float, seed: int, repeats: int) -> List[np.ndarray]:
    """The ES's first `repeats` populations around the controller (OpenAI-ES's own ask,
    mirrored pairs θ ± σε, seeded by `seed`)."""
    from mjvar.es import ESConfig, OpenAIES
    es = OpenAIES(controller.params.size, ESConfig(pop_size=pop_size, sigma=sigma), seed=seed,
                  init_params=controller.params)
    return [es.ask() for _ in range(repeats)]


def episode_seeds(seed: int, repeat: int, pop_size: int, episodes: int) -> np.ndarray:
    """[2, pop, k] episode seeds of repeat `repeat`'s two evaluations; rows 2i and 2i+1 (a
    mirrored pair) share theirs within each evaluation, as in training."""
    rng = np.random.default_rng([seed, IVSCAN_STREAM, repeat])
    return np.repeat(rng.integers(0, SEED_HIGH, size=(2, pop_size // 2, episodes)), 2, axis=1)


def scan(p: Plan, backend=None) -> dict:
    """Run the scan of plan `p` and return the JSON dictionary."""
    from mjvar.evaluation.parallel import LocalBackend
    c, cfg = p.controller, p.cfg
    own = backend is None
    if own:
        backend = LocalBackend(c.task, c.reward, p.base, c.hidden, workers=cfg.workers, weights=c.reward_weights)
    try:
        pops = populations(c, p.pop_size, p.sigma, cfg.seed, cfg.repeats)
        seeds = [episode_seeds(cfg.seed, r, p.pop_size, p.episodes) for r in range(cfg.repeats)]
        iv, fit, div, steps = [], [], [], 0
        for a in p.grid:
            noise = with_amplitude(p.base, cfg.variation, a)
            iv_a, fit_a, div_a = [], [], 0
            for pop, s in zip(pops, seeds):
                res = backend.evaluate(np.concatenate([pop, pop]), c.normalizer, s.reshape(-1, p.episodes),
                                       noise=noise)
                f = res.fitness
                iv_a.append(impact_of_variations(f[:p.pop_size], f[p.pop_size:]))
                fit_a.append(float(f.mean()))
                div_a += int(res.diverged.sum())
                steps += res.steps
            iv.append(iv_a)
            fit.append(float(np.mean(fit_a)))
            div.append(div_a)
    finally:
        if own:
            backend.close()
    iv = np.asarray(iv)
    sn = np.vectorize(snr, otypes=[float])(iv)
    kind = variation(cfg.variation)
    result = {
        "format": FORMAT,
        **p.source,
        "task": c.task, "reward": c.reward,
        **{k: getattr(c, k) for k in ("reward_alive", "reward_stall") if getattr(c, k) is not None},
        "controller_meta": dict(c.meta),
        "variation": cfg.variation, "field": f"noise.{kind.field}", "others": cfg.others,
        "base_noise": p.base.to_dict(),
        "pop_size": p.pop_size, "sigma": p.sigma, "episodes": p.episodes, "repeats": cfg.repeats,
        "seed": cfg.seed,
        "chance_iv": chance_iv(p.pop_size), "chance_snr": snr(chance_iv(p.pop_size)),
        "amplitudes": list(p.grid),
        "iv": iv.tolist(), "snr": sn.tolist(),
        "iv_mean": iv.mean(axis=1).tolist(), "iv_std": iv.std(axis=1).tolist(),
        "snr_mean": sn.mean(axis=1).tolist(), "snr_std": sn.std(axis=1).tolist(),
        "fitness_mean": fit, "diverged": div, "steps": steps,
    }
    return result


def write(result: dict, out: pathlib.Path, figure: bool) -> List[pathlib.Path]:
    from mjvar.store.fileio import atomic_write
    out.parent.mkdir(parents=True, exist_ok=True)
    text = (json.dumps(result, indent=2) + "\n").encode()
    atomic_write(out, lambda f: f.write(text))
    written = [out]
    if figure:
        png = out.with_suffix(".png")
        plot(result, png)
        written.append(png)
    return written


def plot(result: dict, path: pathlib.Path) -> None:
    """IV (top) and SNR (bottom) against the amplitude: mean ± std over the repeats, each
    repeat a dot, the chance level dashed."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from mjvar.store.fileio import atomic_write
    a = np.asarray(result["amplitudes"])
    fig, axes = plt.subplots(2, 1, sharex=True, figsize=(6.4, 6.0))
    for ax, name, label in ((axes[0], "iv", "IV"), (axes[1], "snr", "SNR")):
        values = np.asarray(result[name])
        ax.plot(np.repeat(a, values.shape[1]), values.ravel(), "o", color="0.6", ms=3, label="repeats")
        ax.errorbar(a, result[f"{name}_mean"], yerr=result[f"{name}_std"], color="C0", marker="s", ms=4,
                    capsize=3, label="mean ± std")
        chance = result[f"chance_{name}"]
        ax.axhline(chance, color="C3", ls="--",
                   label=f"chance {chance:.3f}" + (" = (s+1)/(3s)" if name == "iv" else ""))
        ax.set_ylabel(label)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8, loc="best")
    positive = a[a > 0]
    if len(positive) and positive.max() / positive.min() >= 20:
        axes[1].set_xscale("symlog", linthresh=float(positive.min()))
        axes[1].set_xlim(-0.2 * float(positive.min()) if a.min() == 0 else None, None)   # no negative decades
    axes[1].set_xlabel(f"{result['variation']} amplitude ({result['field']})")
    axes[0].set_title(f"{result['task']}/{result['reward']}: population {result['pop_size']}, "
                      f"σ {result['sigma']:g}, {result['repeats']} repeats, others {result['others']}", fontsize=9)
    fig.tight_layout()
    import io
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=120, metadata={"Software": None})
    plt.close(fig)
    data = buf.getvalue()
    atomic_write(path, lambda f: f.write(data))


def job(cfg: IvscanConfig) -> int:
    p = plan(cfg)
    t0 = time.perf_counter()
    result = scan(p)
    written = write(result, p.out, cfg.figure)
    for amp, m, s, q in zip(result["amplitudes"], result["iv_mean"], result["iv_std"], result["snr_mean"]):
        print(f"{cfg.variation} {amp:g}: IV {m:.3f} ± {s:.3f}, SNR {100 * q:.0f}%")
    print(f"mjvar.ivscan: chance IV {result['chance_iv']:.3f} (population {p.pop_size}); {result['steps']} steps "
          f"in {time.perf_counter() - t0:.1f} s; wrote {', '.join(map(str, written))}", flush=True)
    return 0


def main(argv: Optional[Sequence[str]] = None) -> int:
    return hydra_app("mjvar.ivscan", IvscanConfig, job, argv, about=ABOUT, check=plan)
