//! The SHIPPED learned policy (`policies/cube_sac.safetensors`, never retrained here):
//! reach rate on random obstacle-free tasks, collisions on the shipped obstacle scenarios
//! without a filter, no unsafe entry through `barrier` and `clf-cbf`; ONNX actors against
//! NumPy. (Training runs are tested in crates/train, `hclbf train-policy` in crates/cli.)

use std::path::PathBuf;

use hclbf::certify::{CertifyOptions, Verdict, certify};
use hclbf::filter::{
    BarrierField, BarrierFilter, ClfCbfFilter, FilterSettings, GridField, SafetyFilter,
};
use hclbf::policy::cube::{CubeConfig, CubeEnv, StepEnd};
use hclbf::policy::{Actor, Admittance, LearnedPolicy, Policy, Rng};
use hclbf::scenario::{FilterKind, PolicyKind};
use hclbf::sim::run_field_loop;
use hclbf::{CellKind, Field, Problem, SolvedScenario};

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn shipped() -> LearnedPolicy {
    hclbf::io::load_actor(&root().join("policies/cube_sac.safetensors"))
        .expect("the shipped actor loads")
}

/// 200 tasks from a fixed seed (distinct from the trainer's streams and its evaluation
/// seed), starts at rest and goals uniform in the ±0.4 m square.
fn tasks() -> Vec<([f64; 2], [f64; 2])> {
    let mut rng = Rng::new(0x5EED_0200);
    let mut env = CubeEnv::new(CubeConfig::default());
    (0..200)
        .map(|_| {
            env.reset(&mut rng);
            (env.position(), env.goal())
        })
        .collect()
}

#[test]
fn reaches_the_goal_in_the_cube_environment() {
    let mut pol = shipped();
    let cfg = CubeConfig::default();
    let mut env = CubeEnv::new(cfg);
    let mut reached = 0;
    for (x, g) in tasks() {
        env.reset_to(x, g);
        loop {
            // The policy sees exactly what the trainer's observation holds.
            let f = pol.force(
                hclbf::Point::from(env.position()),
                hclbf::Vector::from(env.velocity()),
                0.0,
                hclbf::Point::from(env.goal()),
            );
            let a = [(f[0] / cfg.f_max) as f32, (f[1] / cfg.f_max) as f32];
            match env.step(a).end {
                StepEnd::Running => {}
                StepEnd::Success => {
                    reached += 1;
                    break;
                }
                _ => break,
            }
        }
    }
    let rate = reached as f64 / 200.0;
    println!("cube environment: reached (‖x − g‖ < 2 cm at < 5 cm/s) in {reached}/200 = {rate}");
    assert!(rate >= 0.95, "reach rate {rate}");
}

#[test]
fn reaches_the_goal_in_the_kinematic_admittance_loop() {
    // The filters' loop: v = αF applied directly (the cube's m → 0 limit), Δt = 0.01 s.
    let mut pol = shipped();
    let adm = Admittance::new(pol.spec().alpha).unwrap();
    let mut reached = 0;
    for (x, g) in tasks() {
        let (mut p, mut v) = (x, [0.0, 0.0]);
        for k in 0..1000 {
            let u = adm.nominal(&mut pol, p.into(), v.into(), k as f64 * 0.01, g.into());
            p = [p[0] + u[0] * 0.01, p[1] + u[1] * 0.01];
            v = <[f64; 2]>::from(u);
            if (p[0] - g[0]).hypot(p[1] - g[1]) < 0.02 {
                reached += 1;
                break;
            }
        }
    }
    let rate = reached as f64 / 200.0;
    println!("kinematic loop: within 2 cm of the goal in {reached}/200 = {rate}");
    assert!(rate >= 0.95, "reach rate {rate}");
}

/// Liang–Barsky: does the closed segment `a`–`b` meet the closed box `[lo, hi]`? Written
/// here, independent of the filters' own segment test.
fn segment_meets_box(a: [f64; 2], b: [f64; 2], lo: [f64; 2], hi: [f64; 2]) -> bool {
    let (mut t0, mut t1) = (0.0f64, 1.0f64);
    for i in 0..2 {
        let d = b[i] - a[i];
        for (q, r) in [(a[i] - lo[i], -d), (hi[i] - a[i], d)] {
            if r == 0.0 {
                if q < 0.0 {
                    return false;
                }
            } else {
                let t = q / r;
                if r < 0.0 {
                    t0 = t0.max(t);
                } else {
                    t1 = t1.min(t);
                }
            }
        }
    }
    t0 <= t1
}

/// Whether the step `a`→`b` touches an unsafe cell (or leaves the grid).
fn step_is_unsafe(f: &Field, a: [f64; 2], b: [f64; 2]) -> bool {
    let g = f.grid();
    let (o, h, [nx, ny]) = (g.origin(), g.cell(), g.shape());
    let up = g.upper();
    if [a, b]
        .iter()
        .any(|p| !(p[0] >= o[0] && p[0] <= up[0] && p[1] >= o[1] && p[1] <= up[1]))
    {
        return true;
    }
    let cell = |x: f64, k: usize| (((x - o[k]) / h).floor().max(0.0) as usize).min([nx, ny][k] - 1);
    let (i0, i1) = (cell(a[0].min(b[0]), 0), cell(a[0].max(b[0]), 0));
    let (j0, j1) = (cell(a[1].min(b[1]), 1), cell(a[1].max(b[1]), 1));
    for j in j0.saturating_sub(1)..=(j1 + 1).min(ny - 1) {
        for i in i0.saturating_sub(1)..=(i1 + 1).min(nx - 1) {
            let idx = g.index2(i, j).unwrap();
            if f.kinds()[idx] == CellKind::Unsafe {
                let (lo, hi) = g.cell_square(idx);
                if segment_meets_box(a, b, lo.into(), hi.into()) {
                    return true;
                }
            }
        }
    }
    false
}

struct Case {
    name: String,
    field: Field,
    goal: [f64; 2],
    starts: Vec<[f64; 2]>,
    /// The first `anywhere` starts are the scenario's and the random free ones.
    anywhere: usize,
}

/// Every shipped scenario with obstacles, at a phase where they are in the field (the
/// moving obstacle at t = 5 s), goal 0; the goal point is the centroid of the goal cells.
/// Starts: the scenario's own, then 10 random free cell centres from a fixed seed, then 10
/// random free cell centres with `V ≤ 0.98 c*`.
fn cases() -> Vec<Case> {
    let mut out = Vec::new();
    for (file, at) in [
        ("tabletop", 0.0),
        ("narrow_passage", 0.0),
        ("maze", 0.0),
        ("several_goals", 0.0),
        ("moving_obstacle", 5.0),
    ] {
        let path = root().join(format!("examples/{file}.toml"));
        let sc = hclbf::io::read_scenario(&path).unwrap();
        let solved = SolvedScenario::solve(Problem::new(sc, file).unwrap()).unwrap();
        let problem = solved.problem();
        let field = (*solved.field_at(at, 0).unwrap().field).clone();
        let g = field.grid();
        let goals: Vec<[f64; 2]> = (0..g.len())
            .filter(|&i| field.kinds()[i] == CellKind::Goal)
            .map(|i| g.center(i).into())
            .collect();
        let n = goals.len() as f64;
        let goal = [
            goals.iter().map(|p| p[0]).sum::<f64>() / n,
            goals.iter().map(|p| p[1]).sum::<f64>() / n,
        ];
        let mut starts = problem.scenario.starts.clone();
        let mut rng = Rng::new(0xC0_11DE);
        while starts.len() < problem.scenario.starts.len() + 10 {
            let i = rng.below(g.len());
            if field.kinds()[i] == CellKind::Free {
                starts.push(<[f64; 2]>::from(g.center(i)));
            }
        }
        let anywhere = starts.len();
        // And 10 in the certified safe set, where the filters must keep the loop safe.
        let level = 0.98 * GridField::new(&field).certified_level();
        let mut safe = 0;
        while safe < 10 {
            let i = rng.below(g.len());
            if field.kinds()[i] == CellKind::Free && field.value(g.center(i)) <= level {
                starts.push(<[f64; 2]>::from(g.center(i)));
                safe += 1;
            }
        }
        out.push(Case {
            name: file.into(),
            field,
            goal,
            starts,
            anywhere,
        });
    }
    out
}

const STEPS: usize = 1500;

#[test]
fn segment_box_reference_by_hand() {
    let (lo, hi) = ([0.0, 0.0], [1.0, 1.0]);
    assert!(segment_meets_box([-1.0, 0.5], [2.0, 0.5], lo, hi)); // straight through
    assert!(segment_meets_box([-1.0, -1.0], [0.0, 0.0], lo, hi)); // touches a corner
    assert!(segment_meets_box([0.2, 0.2], [0.3, 0.4], lo, hi)); // inside
    assert!(!segment_meets_box([-1.0, 0.5], [-0.1, 0.5], lo, hi)); // stops short
    assert!(!segment_meets_box([-0.5, 0.0], [0.0, 1.6], lo, hi)); // passes the corner (0, 1.6)
    assert!(!segment_meets_box([2.0, -1.0], [2.0, 3.0], lo, hi)); // parallel, outside
}

#[test]
fn unfiltered_it_collides_and_filtered_it_never_enters_an_unsafe_cell() {
    let mut pol = shipped();
    let adm = Admittance::new(pol.spec().alpha).unwrap();
    let (mut episodes, mut collided) = (0, 0);
    let (mut episodes_anywhere, mut collided_anywhere) = (0, 0);
    let (mut filtered, mut skipped) = (0, 0);
    for case in cases() {
        let f = &case.field;
        let gf = GridField::new(f);
        let c = 0.98 * gf.certified_level();
        let s = FilterSettings::builder()
            .level(c)
            .dt(0.01)
            .u_max(1.0)
            .build()
            .unwrap();
        let (mut case_collided, mut case_collided_anywhere) = (0, 0);
        for (n, &p0) in case.starts.iter().enumerate() {
            // Unfiltered: the same kinematic loop without a filter.
            episodes += 1;
            episodes_anywhere += usize::from(n < case.anywhere);
            let (mut p, mut v) = (p0, [0.0, 0.0]);
            for k in 0..STEPS {
                let u = adm.nominal(
                    &mut pol,
                    p.into(),
                    v.into(),
                    k as f64 * 0.01,
                    case.goal.into(),
                );
                let q = [p[0] + u[0] * 0.01, p[1] + u[1] * 0.01];
                if step_is_unsafe(f, p, q) {
                    case_collided += 1;
                    case_collided_anywhere += usize::from(n < case.anywhere);
                    break;
                }
                (p, v) = (q, u.into());
            }
            // Filtered, from starts in the certified safe set {V ≤ c} (elsewhere the
            // barrier promises nothing).
            if gf.value(p0.into()) > c {
                skipped += 1;
                continue;
            }
            let mut filters: Vec<Box<dyn SafetyFilter<GridField>>> = vec![
                Box::new(BarrierFilter::new(s, &gf).unwrap()),
                Box::new(ClfCbfFilter::new(s, &gf).unwrap()),
            ];
            for filt in &mut filters {
                filtered += 1;
                let trace = run_field_loop(&gf, filt.as_mut(), &mut pol, adm, p0, case.goal, STEPS);
                for st in &trace {
                    assert!(
                        !step_is_unsafe(f, st.p, st.out.next.into()),
                        "{}: {} from {p0:?} enters an unsafe cell at {:?} → {:?}",
                        case.name,
                        filt.name(),
                        st.p,
                        st.out.next
                    );
                }
            }
        }
        println!(
            "{}: unfiltered, {case_collided_anywhere}/{} episodes from the scenario's and random free starts collide ({:.0}%); {case_collided}/{} counting the 10 starts in {{V <= c}} too",
            case.name,
            case.anywhere,
            100.0 * case_collided_anywhere as f64 / case.anywhere as f64,
            case.starts.len()
        );
        collided += case_collided;
        collided_anywhere += case_collided_anywhere;
    }
    let share = collided_anywhere as f64 / episodes_anywhere as f64;
    println!(
        "unfiltered: {collided}/{episodes} episodes collide; from the scenario's and random free starts {collided_anywhere}/{episodes_anywhere} ({share:.2}); filtered: {filtered} runs safe, {skipped} starts outside {{V ≤ c}} skipped"
    );
    // Measured 38/62 with the shipped actor; half is "a large share" with margin.
    assert!(share >= 0.5, "collision share {share}");
    assert!(filtered >= 40, "only {filtered} filtered runs");
}

#[cfg(feature = "onnx")]
fn onnx_fixture(name: &str) -> Vec<u8> {
    std::fs::read(root().join("tests/fixtures/onnx").join(name)).unwrap()
}

#[cfg(feature = "onnx")]
const ONNX_SPEC: hclbf::policy::ActorSpec = hclbf::policy::ActorSpec {
    f_max: 2.0,
    pos_scale: 0.4,
    vel_scale: 0.5,
    alpha: 0.5,
};

#[cfg(feature = "onnx")]
#[test]
fn onnx_actor_matches_numpy_and_wrong_sizes_are_errors() {
    use hclbf::policy::{ActorError, OnnxPolicy};
    let pol = OnnxPolicy::from_onnx(&onnx_fixture("actor.onnx"), ONNX_SPEC, "actor.onnx").unwrap();
    let flat =
        OnnxPolicy::from_onnx(&onnx_fixture("actor_unbatched.onnx"), ONNX_SPEC, "u").unwrap();
    let expected: serde_json::Value =
        serde_json::from_slice(&onnx_fixture("actor_expected.json")).unwrap();
    let obs = expected["obs"].as_array().unwrap();
    let act = expected["action"].as_array().unwrap();
    assert_eq!(obs.len(), 4);
    for (o, a) in obs.iter().zip(act) {
        let o: Vec<f32> = o
            .as_array()
            .unwrap()
            .iter()
            .map(|x| x.as_f64().unwrap() as f32)
            .collect();
        let got = pol.action(&[o[0], o[1], o[2], o[3]]);
        let got_flat = flat.action(&[o[0], o[1], o[2], o[3]]);
        for k in 0..2 {
            assert!(
                (got[k] - got_flat[k]).abs() < 1e-6,
                "{got:?} vs {got_flat:?}"
            );
        }
        for k in 0..2 {
            let want = a[k].as_f64().unwrap();
            // NumPy computed in f64, tract in f32 over three 8-wide layers: 1e-5 absolute.
            assert!(
                (f64::from(got[k]) - want).abs() < 1e-5,
                "{o:?}: {got:?} vs {a:?}"
            );
        }
    }
    // Through the Policy interface: obs row 0 is (g − p)/0.4 = (0.5, −0.25), v/0.5 = (0, 0.1).
    let mut p = pol.clone();
    let f = p.force(
        hclbf::point(0.0, 0.0),
        hclbf::vector(0.0, 0.05),
        0.0,
        hclbf::point(0.2, -0.1),
    );
    let a0 = act[0].as_array().unwrap();
    for k in 0..2 {
        assert!((f[k] - 2.0 * a0[k].as_f64().unwrap()).abs() < 2e-5, "{f:?}");
    }
    for (file, which, found) in [
        ("actor_in3.onnx", "input", 3),
        ("actor_out3.onnx", "output", 3),
    ] {
        match OnnxPolicy::from_onnx(&onnx_fixture(file), ONNX_SPEC, file) {
            Err(ActorError::Layout {
                which: w,
                expected,
                found: f,
                ..
            }) => {
                assert_eq!((w, f), (which, found), "{file}");
                assert_eq!(expected, if which == "input" { 4 } else { 2 });
            }
            other => panic!("{file}: {other:?}"),
        }
    }
    assert!(matches!(
        OnnxPolicy::from_onnx(b"not onnx", ONNX_SPEC, "x.onnx"),
        Err(ActorError::Onnx { .. })
    ));
    let bad = hclbf::policy::ActorSpec {
        f_max: f64::NAN,
        ..ONNX_SPEC
    };
    assert!(OnnxPolicy::from_onnx(&onnx_fixture("actor.onnx"), bad, "a").is_err());
}

/// `hclbf certify` with the learned policy among the policies, on every shipped scenario
/// (all filter with `barrier` or `clf-cbf`), in the scenario's own loop (its `dt`, every
/// phase, the learned policy at its training admittance): no learned run enters an unsafe
/// square, and the verdict is `certified` on every one (the robot model's speed bound slows
/// the learned policy, so on `moving_obstacle` the box appears over some of its runs, which
/// leave it before it opens).
#[test]
fn certify_with_the_learned_policy_is_certified() {
    let dir = root().join("examples");
    let mut paths: Vec<PathBuf> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "toml"))
        .collect();
    paths.sort();
    assert!(paths.len() >= 5);
    for path in paths {
        let mut sc = hclbf::io::read_scenario(&path).unwrap();
        let name = sc.name.clone();
        assert!(
            matches!(sc.filter.kind, FilterKind::Barrier | FilterKind::ClfCbf),
            "{name}"
        );
        sc.policy.kind = PolicyKind::Learned;
        sc.policy.learned.actor = Some(Actor::shipped());
        let solved = SolvedScenario::solve(Problem::new(sc, &name).unwrap()).unwrap();
        let cert = certify(
            &solved,
            &CertifyOptions {
                cases: 8,
                ..CertifyOptions::default()
            },
            &mut |_, _| {},
        )
        .unwrap();
        let learned: Vec<_> = cert
            .runs
            .iter()
            .filter(|r| r.kind == PolicyKind::Learned)
            .collect();
        let starts = cert
            .runs
            .iter()
            .filter(|r| r.kind == PolicyKind::Goal)
            .count();
        assert_eq!(learned.len(), starts, "{name}: one learned run per start");
        for r in &learned {
            assert!(
                r.sim.violations.is_empty(),
                "{name}: learned from {:?} enters an unsafe square: {:?}",
                r.start,
                r.sim.violations.first()
            );
        }
        let reached = learned
            .iter()
            .filter(|r| r.sim.summary.goal_reached)
            .count();
        println!(
            "{name} ({}): certify with the learned policy: {:?}; {} learned runs safe, {reached} reached every goal",
            cert.filter.name(),
            cert.verdict,
            learned.len()
        );
        let safety = cert
            .checks
            .iter()
            .find(|c| c.name == "closed-loop-safety")
            .unwrap();
        assert_eq!(
            safety.verdict,
            Verdict::Certified,
            "{name}: {:?}",
            safety.figures
        );
        // Every scenario, moving_obstacle included: a learned run over which the box
        // appears leaves it before it opens (docs/FILTERS.md, "Regions that appear").
        assert_eq!(
            cert.verdict,
            Verdict::Certified,
            "{name}: {:?}",
            cert.checks
        );
    }
}
