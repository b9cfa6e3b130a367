//! The virtual cube: a planar rigid body of mass `m` pushed by a bounded task-space force,
//! with the admittance damping `v/α` (so a constant force settles at the velocity `αF`,
//! the kinematic closed loop of `crate::filter` being the limit `m → 0`).
//!
//! Observation (4 numbers, `f32`), exactly:
//! `[(g_x − x_x)/POS_SCALE, (g_y − x_y)/POS_SCALE, v_x/VEL_SCALE, v_y/VEL_SCALE]`.
//! Action (2 numbers in `[−1, 1]`): the force `F = f_max · a`.

use super::{Mlp, Rng};

/// Metres per unit of the relative-goal observation (the tabletop's half side).
pub const POS_SCALE: f64 = 0.4;
/// Metres per second per unit of the velocity observation.
pub const VEL_SCALE: f64 = 0.5;
/// Length of the observation vector.
pub const OBS_DIM: usize = 4;
/// Length of the action vector.
pub const ACT_DIM: usize = 2;

/// The cube and its task distribution. All lengths in metres, times in seconds.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CubeConfig {
    /// Mass (kg).
    pub mass: f64,
    /// Admittance `α` (m/s per N): damping force `−v/α`.
    pub alpha: f64,
    /// Per-component force bound (N).
    pub f_max: f64,
    /// Control period (the filters' default `Δt`).
    pub dt: f64,
    /// Starts and goals are uniform in `[−half_side, half_side]²`.
    pub half_side: f64,
    /// The episode ends with the out-of-bounds penalty when `|x_i| > bound`.
    pub bound: f64,
    /// Goal reached: `‖x − g‖ < goal_radius` …
    pub goal_radius: f64,
    /// … and `‖v‖ < goal_speed`.
    pub goal_speed: f64,
    /// Steps before an episode is truncated (not terminal: the critic bootstraps through).
    pub max_steps: usize,
    /// Reward added on reaching the goal (the episode then ends).
    pub success_bonus: f64,
    /// Reward added on leaving the bounds (the episode then ends).
    pub out_penalty: f64,
    /// Least start–goal distance of a sampled task.
    pub min_distance: f64,
}

impl Default for CubeConfig {
    fn default() -> Self {
        CubeConfig {
            mass: 0.05,
            alpha: 0.5,
            f_max: 1.0,
            dt: 0.01,
            half_side: 0.4,
            bound: 0.5,
            goal_radius: 0.02,
            goal_speed: 0.05,
            max_steps: 300,
            success_bonus: 10.0,
            // Larger than any discounted sum of step costs (≤ 1.2 / (1 − 0.99)), so leaving
            // is never a way to end the costs early.
            out_penalty: -150.0,
            min_distance: 0.05,
        }
    }
}

/// How a step ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum StepEnd {
    /// The episode goes on.
    Running,
    /// Goal reached (terminal).
    Success,
    /// Left the bounds (terminal).
    OutOfBounds,
    /// Step limit (not terminal for learning).
    Truncated,
}

/// The result of one step.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Step {
    /// Observation after the step.
    pub obs: [f32; OBS_DIM],
    /// Reward of the step.
    pub reward: f64,
    /// How the step ended.
    pub end: StepEnd,
}

/// The cube environment.
#[derive(Debug, Clone)]
pub struct CubeEnv {
    cfg: CubeConfig,
    x: [f64; 2],
    v: [f64; 2],
    goal: [f64; 2],
    steps: usize,
}

/// The observation of position `x`, velocity `v`, goal `g` (the layout in the module doc).
pub fn observe(x: [f64; 2], v: [f64; 2], g: [f64; 2]) -> [f32; OBS_DIM] {
    [
        ((g[0] - x[0]) / POS_SCALE) as f32,
        ((g[1] - x[1]) / POS_SCALE) as f32,
        (v[0] / VEL_SCALE) as f32,
        (v[1] / VEL_SCALE) as f32,
    ]
}

impl CubeEnv {
    /// A cube at rest at the origin with its goal at the origin; call [`CubeEnv::reset`].
    pub fn new(cfg: CubeConfig) -> CubeEnv {
        CubeEnv {
            cfg,
            x: [0.0; 2],
            v: [0.0; 2],
            goal: [0.0; 2],
            steps: 0,
        }
    }
    /// The configuration.
    pub fn config(&self) -> &CubeConfig {
        &self.cfg
    }
    /// Position.
    pub fn position(&self) -> [f64; 2] {
        self.x
    }
    /// Velocity.
    pub fn velocity(&self) -> [f64; 2] {
        self.v
    }
    /// Goal.
    pub fn goal(&self) -> [f64; 2] {
        self.goal
    }
    /// A new task: start at rest and goal uniform in the square, at least `min_distance`
    /// apart.
    pub fn reset(&mut self, rng: &mut Rng) -> [f32; OBS_DIM] {
        let h = self.cfg.half_side;
        loop {
            let x = [rng.uniform(-h, h), rng.uniform(-h, h)];
            let g = [rng.uniform(-h, h), rng.uniform(-h, h)];
            if (g[0] - x[0]).hypot(g[1] - x[1]) >= self.cfg.min_distance {
                return self.reset_to(x, g);
            }
        }
    }
    /// A given task: start at rest at `x`, goal `g`.
    pub fn reset_to(&mut self, x: [f64; 2], g: [f64; 2]) -> [f32; OBS_DIM] {
        self.x = x;
        self.v = [0.0; 2];
        self.goal = g;
        self.steps = 0;
        observe(self.x, self.v, self.goal)
    }
    /// One control period under action `a` (clamped to `[−1, 1]`; NaN counts as 0):
    /// semi-implicit Euler, velocity first, then position with the new velocity.
    pub fn step(&mut self, a: [f32; ACT_DIM]) -> Step {
        let c = &self.cfg;
        for (i, &ai) in a.iter().enumerate() {
            let ai = f64::from(ai);
            let ai = if ai.is_nan() {
                0.0
            } else {
                ai.clamp(-1.0, 1.0)
            };
            let f = c.f_max * ai - self.v[i] / c.alpha;
            self.v[i] += f / c.mass * c.dt;
            self.x[i] += self.v[i] * c.dt;
        }
        self.steps += 1;
        let d = (self.goal[0] - self.x[0]).hypot(self.goal[1] - self.x[1]);
        let mut reward = -d - 0.01;
        let end = if self.x.iter().any(|xi| xi.abs() > c.bound) {
            reward += c.out_penalty;
            StepEnd::OutOfBounds
        } else if d < c.goal_radius && self.v[0].hypot(self.v[1]) < c.goal_speed {
            reward += c.success_bonus;
            StepEnd::Success
        } else if self.steps >= c.max_steps {
            StepEnd::Truncated
        } else {
            StepEnd::Running
        };
        Step {
            obs: observe(self.x, self.v, self.goal),
            reward,
            end,
        }
    }
}

/// The deterministic action `tanh(mean)` of a plain actor.
pub fn act(actor: &Mlp, obs: &[f32; OBS_DIM]) -> [f32; ACT_DIM] {
    let m = actor.forward(obs);
    [m[0].tanh(), m[1].tanh()]
}

/// Success rate and mean return of the deterministic `actor` on `episodes` tasks drawn
/// from `seed`.
pub fn evaluate(actor: &Mlp, cube: CubeConfig, episodes: usize, seed: u64) -> (f64, f64) {
    let mut rng = Rng::new(seed);
    let mut env = CubeEnv::new(cube);
    let (mut wins, mut total) = (0usize, 0.0);
    for _ in 0..episodes {
        let mut obs = env.reset(&mut rng);
        loop {
            let s = env.step(act(actor, &obs));
            total += s.reward;
            obs = s.obs;
            match s.end {
                StepEnd::Running => {}
                StepEnd::Success => {
                    wins += 1;
                    break;
                }
                _ => break,
            }
        }
    }
    let n = episodes.max(1) as f64;
    (wins as f64 / n, total / n)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn constant_force_settles_at_the_admittance_velocity() {
        let cfg = CubeConfig {
            bound: 1e9,
            max_steps: usize::MAX,
            ..CubeConfig::default()
        };
        let mut env = CubeEnv::new(cfg);
        env.reset_to([0.0, 0.0], [100.0, 100.0]);
        for _ in 0..500 {
            env.step([1.0, -0.5]);
        }
        // Steady state of m v' = F − v/α is v = αF; the discrete map v ← v(1 − dt/(mα)) +
        // F dt/m has the same fixed point and contracts by 0.6 per step.
        let v = env.velocity();
        assert!(
            (v[0] - 0.5).abs() < 1e-12 && (v[1] + 0.25).abs() < 1e-12,
            "{v:?}"
        );
    }

    #[test]
    fn rewards_and_ends() {
        let mut env = CubeEnv::new(CubeConfig::default());
        env.reset_to([0.0, 0.0], [0.3, 0.4]);
        let s = env.step([0.0, 0.0]);
        assert_eq!(s.end, StepEnd::Running);
        assert!((s.reward - (-0.5 - 0.01)).abs() < 1e-12);
        assert_eq!(s.obs, observe([0.0, 0.0], [0.0, 0.0], [0.3, 0.4]));
        env.reset_to([0.0, 0.0], [0.005, 0.0]);
        let s = env.step([0.0, 0.0]);
        assert_eq!(s.end, StepEnd::Success);
        assert!((s.reward - (10.0 - 0.005 - 0.01)).abs() < 1e-12);
        env.reset_to([0.4999, 0.0], [0.0, 0.0]);
        let mut end = StepEnd::Running;
        for _ in 0..20 {
            end = env.step([1.0, f32::NAN]).end;
            if end != StepEnd::Running {
                break;
            }
        }
        assert_eq!(end, StepEnd::OutOfBounds);
        env.reset_to([0.0, 0.0], [0.3, 0.0]);
        let ends: Vec<_> = (0..300).map(|_| env.step([0.0, 0.0]).end).collect();
        assert_eq!(ends[299], StepEnd::Truncated);
        assert!(ends[..299].iter().all(|e| *e == StepEnd::Running));
    }
}
