//! Fuzzed actions on every shipped scenario: nothing panics, malformed actions are
//! rejected and change nothing, and the invariants hold after every step
//! (`skirmish bench fuzz` runs the same at a million actions).

mod common;

use skirmish::fuzz::fuzz;
use skirmish::scenario::SHIPPED_SCENARIOS;

#[test]
fn every_shipped_scenario_survives_random_and_malformed_actions() {
    let mut episodes = 0;
    for (name, _) in SHIPPED_SCENARIOS {
        let report = fuzz(&common::scenario(name), 1_500, 7).unwrap_or_else(|v| panic!("{v}"));
        assert_eq!(report.actions, 1_500);
        // About half the draws are malformed; both kinds were really exercised.
        assert!(
            (400..1_100).contains(&report.rejected),
            "{name}: {} rejected",
            report.rejected
        );
        episodes += report.episodes;
    }
    assert!(episodes >= 17, "episodes ended along the way: {episodes}");
}

#[test]
fn fuzzing_is_seeded() {
    let s = common::scenario("8m");
    assert_eq!(fuzz(&s, 500, 3).unwrap(), fuzz(&s, 500, 3).unwrap());
}
