//! Soft Actor–Critic (Haarnoja et al. 2018, with automatic entropy tuning): twin critics
//! with Polyak-averaged targets, a uniform replay buffer, a tanh-squashed Gaussian actor.
//!
//! Every random choice (initial weights, exploration, tasks, minibatches, the actor's
//! noise) comes from streams seeded by `TrainConfig::seed`; candle's CPU kernels are
//! deterministic for fixed shapes (its matrix products split work over output blocks only,
//! never over the summed dimension), so the same seed gives bit-identical weights.

use candle_core::{D, Device, Tensor, Var};
use candle_nn::{AdamW, Optimizer, ParamsAdamW};

use hclbf::policy::cube::{ACT_DIM, CubeConfig, CubeEnv, OBS_DIM, StepEnd, evaluate};
use hclbf::policy::{Mlp, Rng};

use super::TrainError;
use super::net::Net;

/// Training hyper-parameters (defaults in `Default`, documented in docs/POLICY.md).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TrainConfig {
    /// Environment steps.
    pub steps: usize,
    /// Seed of every random stream.
    pub seed: u64,
    /// Steps of uniform random actions before learning starts.
    pub warmup: usize,
    /// Minibatch size.
    pub batch: usize,
    /// Width of each of the two hidden layers (actor and critics).
    pub hidden: usize,
    /// Discount.
    pub gamma: f64,
    /// Polyak factor of the target critics.
    pub tau: f64,
    /// Adam learning rate (actor, critics, temperature).
    pub lr: f64,
    /// Evaluate the deterministic actor every this many steps.
    pub eval_every: usize,
    /// Evaluation episodes (fixed tasks).
    pub eval_episodes: usize,
    /// The environment.
    pub cube: CubeConfig,
}

impl Default for TrainConfig {
    fn default() -> Self {
        TrainConfig {
            steps: 60_000,
            seed: 1,
            warmup: 2_000,
            batch: 128,
            hidden: 64,
            gamma: 0.99,
            tau: 0.005,
            lr: 1e-3,
            eval_every: 2_000,
            eval_episodes: 20,
            cube: CubeConfig::default(),
        }
    }
}

/// One point of the learning curve.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CurvePoint {
    /// Environment steps so far.
    pub step: usize,
    /// Episodes finished so far.
    pub episodes: usize,
    /// Mean return of the last (up to) 20 training episodes.
    pub train_return: f64,
    /// Success rate of the deterministic actor on the evaluation tasks.
    pub eval_success: f64,
    /// Mean return of the deterministic actor on the evaluation tasks.
    pub eval_return: f64,
    /// Entropy temperature `α_ent`.
    pub temperature: f64,
    /// Last critic loss.
    pub critic_loss: f64,
}

/// What a training run returns.
#[derive(Debug, Clone)]
pub struct TrainOutput {
    /// The deterministic actor: observation → pre-tanh mean action.
    pub actor: Mlp,
    /// The learning curve.
    pub curve: Vec<CurvePoint>,
}

const LOG_STD_MIN: f64 = -5.0;
const LOG_STD_MAX: f64 = 2.0;

fn check(cfg: &TrainConfig) -> Result<(), TrainError> {
    let bad = |name, value: f64, requirement| {
        Err(TrainError::InvalidConfig {
            name,
            value,
            requirement,
        })
    };
    if cfg.steps == 0 {
        return bad("steps", 0.0, "at least 1");
    }
    if cfg.batch == 0 {
        return bad("batch", 0.0, "at least 1");
    }
    if cfg.hidden == 0 {
        return bad("hidden", 0.0, "at least 1");
    }
    if cfg.eval_every == 0 {
        return bad("eval_every", 0.0, "at least 1");
    }
    if !(cfg.gamma > 0.0 && cfg.gamma < 1.0) {
        return bad("gamma", cfg.gamma, "in (0, 1)");
    }
    if !(cfg.tau > 0.0 && cfg.tau <= 1.0) {
        return bad("tau", cfg.tau, "in (0, 1]");
    }
    if !(cfg.lr > 0.0 && cfg.lr.is_finite()) {
        return bad("lr", cfg.lr, "a finite number > 0");
    }
    Ok(())
}

struct Replay {
    obs: Vec<f32>,
    act: Vec<f32>,
    rew: Vec<f32>,
    next: Vec<f32>,
    done: Vec<f32>,
}

impl Replay {
    fn len(&self) -> usize {
        self.rew.len()
    }
    fn push(
        &mut self,
        o: &[f32; OBS_DIM],
        a: &[f32; ACT_DIM],
        r: f64,
        n: &[f32; OBS_DIM],
        d: bool,
    ) {
        self.obs.extend_from_slice(o);
        self.act.extend_from_slice(a);
        self.rew.push(r as f32);
        self.next.extend_from_slice(n);
        self.done.push(if d { 1.0 } else { 0.0 });
    }
    fn sample(&self, b: usize, rng: &mut Rng) -> candle_core::Result<[Tensor; 5]> {
        let idx: Vec<usize> = (0..b).map(|_| rng.below(self.len())).collect();
        let pick = |src: &[f32], w: usize| -> Vec<f32> {
            idx.iter()
                .flat_map(|&i| src[i * w..(i + 1) * w].iter().copied())
                .collect()
        };
        let dev = &Device::Cpu;
        Ok([
            Tensor::from_vec(pick(&self.obs, OBS_DIM), (b, OBS_DIM), dev)?,
            Tensor::from_vec(pick(&self.act, ACT_DIM), (b, ACT_DIM), dev)?,
            Tensor::from_vec(pick(&self.rew, 1), (b, 1), dev)?,
            Tensor::from_vec(pick(&self.next, OBS_DIM), (b, OBS_DIM), dev)?,
            Tensor::from_vec(pick(&self.done, 1), (b, 1), dev)?,
        ])
    }
}

struct Agent {
    actor: Net,
    q1: Net,
    q2: Net,
    q1t: Net,
    q2t: Net,
    log_temp: Var,
}

impl Agent {
    /// Squashed sample and its log-density for noise `eps` `[b, ACT_DIM]`.
    fn sample(&self, obs: &Tensor, eps: &Tensor) -> candle_core::Result<(Tensor, Tensor)> {
        let out = self.actor.forward(obs)?;
        let mean = out.narrow(1, 0, ACT_DIM)?;
        let log_std = out
            .narrow(1, ACT_DIM, ACT_DIM)?
            .clamp(LOG_STD_MIN, LOG_STD_MAX)?;
        let u = (&mean + (log_std.exp()? * eps)?)?;
        let a = u.tanh()?;
        let gauss =
            ((eps.sqr()? * -0.5)? - &log_std)?.affine(1.0, -0.5 * std::f64::consts::TAU.ln())?;
        // Change of variables through tanh; 1e-6 keeps the logarithm finite at |a| → 1.
        let jac = (a.sqr()?.affine(-1.0, 1.0 + 1e-6))?.log()?;
        let logp = (gauss - jac)?.sum_keepdim(D::Minus1)?;
        Ok((a, logp))
    }
    fn q(net: &Net, obs: &Tensor, act: &Tensor) -> candle_core::Result<Tensor> {
        net.forward(&Tensor::cat(&[obs, act], 1)?)
    }
}

fn noise(rng: &mut Rng, b: usize) -> candle_core::Result<Tensor> {
    let v: Vec<f32> = (0..b * ACT_DIM).map(|_| rng.normal() as f32).collect();
    Tensor::from_vec(v, (b, ACT_DIM), &Device::Cpu)
}

/// Seeds of the separate streams, so that e.g. changing the batch size does not change the
/// tasks.
fn stream(seed: u64, k: u64) -> Rng {
    Rng::new(seed ^ k.wrapping_mul(0xD1B5_4A32_D192_ED03))
}

/// Seed of the evaluation tasks of the learning curve (fixed, so curves of different runs
/// are comparable).
pub const EVAL_SEED: u64 = 0xE7A1;

/// Runs SAC; `progress` is called after every environment step with the step count and
/// the latest curve point.
pub fn train(
    cfg: &TrainConfig,
    progress: &mut dyn FnMut(usize, Option<&CurvePoint>),
) -> Result<TrainOutput, TrainError> {
    check(cfg)?;
    let mut init = stream(cfg.seed, 1);
    let mut explore = stream(cfg.seed, 2);
    let mut tasks = stream(cfg.seed, 3);
    let mut batches = stream(cfg.seed, 4);
    let h = cfg.hidden;
    let actor = Net::new(&[OBS_DIM, h, h, 2 * ACT_DIM], &mut init)?;
    let q1 = Net::new(&[OBS_DIM + ACT_DIM, h, h, 1], &mut init)?;
    let q2 = Net::new(&[OBS_DIM + ACT_DIM, h, h, 1], &mut init)?;
    let agent = Agent {
        q1t: q1.duplicate()?,
        q2t: q2.duplicate()?,
        actor,
        q1,
        q2,
        log_temp: Var::from_tensor(&Tensor::zeros(1, candle_core::DType::F32, &Device::Cpu)?)?,
    };
    let adam = |vars: Vec<Var>| {
        AdamW::new(
            vars,
            ParamsAdamW {
                lr: cfg.lr,
                weight_decay: 0.0,
                ..ParamsAdamW::default()
            },
        )
    };
    let mut critic_opt = adam([agent.q1.vars(), agent.q2.vars()].concat())?;
    let mut actor_opt = adam(agent.actor.vars())?;
    let mut temp_opt = adam(vec![agent.log_temp.clone()])?;
    let target_entropy = -(ACT_DIM as f64);

    let mut replay = Replay {
        obs: Vec::new(),
        act: Vec::new(),
        rew: Vec::new(),
        next: Vec::new(),
        done: Vec::new(),
    };
    let mut env = CubeEnv::new(cfg.cube);
    let mut obs = env.reset(&mut tasks);
    let mut ep_return = 0.0;
    let mut returns: Vec<f64> = Vec::new();
    let mut curve = Vec::new();
    let mut critic_loss = f64::NAN;
    for step in 0..cfg.steps {
        let a: [f32; ACT_DIM] = if step < cfg.warmup {
            [
                explore.uniform(-1.0, 1.0) as f32,
                explore.uniform(-1.0, 1.0) as f32,
            ]
        } else {
            let o = Tensor::from_vec(obs.to_vec(), (1, OBS_DIM), &Device::Cpu)?;
            let (a, _) = agent.sample(&o, &noise(&mut explore, 1)?)?;
            let v: Vec<f32> = a.flatten_all()?.to_vec1()?;
            [v[0], v[1]]
        };
        let s = env.step(a);
        let terminal = matches!(s.end, StepEnd::Success | StepEnd::OutOfBounds);
        replay.push(&obs, &a, s.reward, &s.obs, terminal);
        ep_return += s.reward;
        obs = s.obs;
        if s.end != StepEnd::Running {
            returns.push(ep_return);
            ep_return = 0.0;
            obs = env.reset(&mut tasks);
        }
        if step >= cfg.warmup && replay.len() >= cfg.batch {
            let [o, a, r, n, d] = replay.sample(cfg.batch, &mut batches)?;
            let temp = agent.log_temp.as_tensor().exp()?;
            // Critic target, no gradient.
            let (an, logpn) = agent.sample(&n, &noise(&mut batches, cfg.batch)?)?;
            let qn = Agent::q(&agent.q1t, &n, &an)?.minimum(&Agent::q(&agent.q2t, &n, &an)?)?;
            let soft = (qn - logpn.broadcast_mul(&temp)?)?;
            let y = (r + (d.affine(-cfg.gamma, cfg.gamma)? * soft)?)?.detach();
            let l1 = candle_nn::loss::mse(&Agent::q(&agent.q1, &o, &a)?, &y)?;
            let l2 = candle_nn::loss::mse(&Agent::q(&agent.q2, &o, &a)?, &y)?;
            let loss = (l1 + l2)?;
            critic_loss = f64::from(loss.to_scalar::<f32>()?);
            if !critic_loss.is_finite() {
                return Err(TrainError::Diverged {
                    step,
                    what: "the critic loss",
                });
            }
            critic_opt.backward_step(&loss)?;
            // Actor: maximise min Q − α log π.
            let (ap, logp) = agent.sample(&o, &noise(&mut batches, cfg.batch)?)?;
            let qp = Agent::q(&agent.q1, &o, &ap)?.minimum(&Agent::q(&agent.q2, &o, &ap)?)?;
            let actor_loss = (logp.broadcast_mul(&temp.detach())? - qp)?.mean_all()?;
            actor_opt.backward_step(&actor_loss)?;
            // Temperature: drive the entropy toward the target.
            let temp_loss = (agent
                .log_temp
                .as_tensor()
                .broadcast_mul(&(logp.detach() + target_entropy)?)?
                .mean_all()?
                * -1.0)?;
            temp_opt.backward_step(&temp_loss)?;
            agent.q1t.polyak(&agent.q1, cfg.tau)?;
            agent.q2t.polyak(&agent.q2, cfg.tau)?;
        }
        let point = if (step + 1) % cfg.eval_every == 0 || step + 1 == cfg.steps {
            let mlp = agent.actor.to_mlp(Some(ACT_DIM))?;
            let (eval_success, eval_return) =
                evaluate(&mlp, cfg.cube, cfg.eval_episodes, EVAL_SEED);
            let recent = &returns[returns.len().saturating_sub(20)..];
            curve.push(CurvePoint {
                step: step + 1,
                episodes: returns.len(),
                train_return: if recent.is_empty() {
                    f64::NAN
                } else {
                    recent.iter().sum::<f64>() / recent.len() as f64
                },
                eval_success,
                eval_return,
                temperature: f64::from(agent.log_temp.as_tensor().exp()?.to_vec1::<f32>()?[0]),
                critic_loss,
            });
            curve.last()
        } else {
            None
        };
        progress(step + 1, point);
    }
    Ok(TrainOutput {
        actor: agent.actor.to_mlp(Some(ACT_DIM))?,
        curve,
    })
}
