//! Every shipped scenario, every start, through the `barrier` and `clf-cbf` filters with the
//! scenario's own policy: no unsafe entry (a hard claim), and every goal reached within the
//! specification's horizon except the documented cases below, which must really fail to
//! reach (so the list cannot go stale) and are explained.

use hclbf::io::read_scenario;
use hclbf::scenario::FilterKind;
use hclbf::sim::{Nominal, SimOptions, horizon, simulate};
use hclbf::{Problem, SolvedScenario};

/// (scenario, filter, start, why it does not reach the goal).
const KNOWN_NOT_REACHING: [(&str, FilterKind, [f64; 2], &str); 1] = [(
    "several_goals",
    FilterKind::ClfCbf,
    [-0.30, -0.30],
    "saddle point: the start, the obstacle and goal A lie on the workspace's diagonal of \
         symmetry; the loop ends at (-0.155, -0.155) in front of the obstacle with the hard \
         barrier and the velocity bound incompatible (BoxDescent fallback), the QP having no \
         sideways component to offer",
)];

#[test]
fn shipped_scenarios_are_safe_and_reach_their_goals() {
    let dir = concat!(env!("CARGO_MANIFEST_DIR"), "/examples");
    let mut runs = 0;
    let mut unexpected = Vec::new();
    let mut known_seen = 0;
    let mut paths: Vec<_> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().and_then(|e| e.to_str()) == Some("toml"))
        .collect();
    paths.sort();
    for path in paths {
        let scenario = read_scenario(&path).unwrap();
        let problem = Problem::new(scenario, &path.display().to_string()).unwrap();
        let solved = SolvedScenario::solve(problem).unwrap();
        let problem = solved.problem();
        let sc = &problem.scenario;
        assert!(!sc.starts.is_empty(), "{}: no [[start]]", path.display());
        for filter in [FilterKind::Barrier, FilterKind::ClfCbf] {
            for &start in &sc.starts {
                let dt = sc.filter.settings.dt();
                let opts = SimOptions {
                    filter,
                    settings: sc.filter.settings,
                    level: sc.filter.level,
                    admittance: sc.policy.admittance,
                    steps: (horizon(problem) / dt).ceil() as usize,
                    stop_at_goal: true,
                };
                let mut nominal = Nominal::from_config(&sc.policy).unwrap();
                let sim = simulate(&solved, &opts, &mut nominal, start).unwrap();
                runs += 1;
                assert!(
                    sim.violations.is_empty(),
                    "{} {filter:?} from {start:?}: unsafe entry {:?}",
                    sc.name,
                    sim.violations.first()
                );
                let known = KNOWN_NOT_REACHING
                    .iter()
                    .find(|(n, f, s, _)| *n == sc.name && *f == filter && *s == start);
                match (sim.summary.goal_reached, known) {
                    (true, None) => {}
                    (false, Some(_)) => known_seen += 1,
                    (false, None) => unexpected.push(format!(
                        "{} {filter:?} from {start:?}: goals reached {:?}",
                        sc.name, sim.summary.goals_reached
                    )),
                    (true, Some((_, _, _, why))) => unexpected.push(format!(
                        "{} {filter:?} from {start:?} now reaches its goals: remove it from \
                         KNOWN_NOT_REACHING ({why})",
                        sc.name
                    )),
                }
            }
        }
    }
    assert!(runs >= 20, "only {runs} runs: are the examples missing?");
    assert!(unexpected.is_empty(), "{}", unexpected.join("\n"));
    assert_eq!(known_seen, KNOWN_NOT_REACHING.len());
}
