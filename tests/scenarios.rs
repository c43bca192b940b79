//! Asset files: every shipped file loads, and each kind of malformed file gets an error
//! naming the file, the line and the field.

use std::path::Path;

use skirmish::scenario::{
    AssetError, Count, SHIPPED_SCENARIOS, Scenario, UnitTypes, resolve_scenario,
};

const GOOD: &str = r#"
name = "test"
time_limit_game_s = 45

[map]
width = 22
height = 16

[player]
unit = "Marine"
count = 8

[enemy]
unit = "Marine"
count = 8

[features]
hp_thresholds = [15, 30]
"#;

fn parse(text: &str) -> Result<Scenario, AssetError> {
    Scenario::parse("bad.toml", text, &UnitTypes::shipped())
}

/// Replaces one line of the good scenario, then expects an error on that line for that field.
fn expect_error(find: &str, replace: &str, field: &str, message_part: &str) {
    assert!(GOOD.contains(find), "{find}");
    let text = GOOD.replacen(find, replace, 1);
    let line = text
        .lines()
        .position(|l| l.contains(replace.lines().next().unwrap()))
        .unwrap()
        + 1;
    let err = parse(&text).expect_err(&format!("{replace} should be rejected"));
    assert_eq!(err.file, "bad.toml");
    assert_eq!((err.line, err.field.as_str()), (line, field), "{err}");
    assert!(err.message.contains(message_part), "{err}");
    // The message a user sees says all three.
    let shown = err.to_string();
    assert!(
        shown.starts_with(&format!("bad.toml:{line}:")) && shown.contains(field),
        "{shown}"
    );
}

#[test]
fn every_shipped_scenario_loads_from_disk_and_embedded() {
    let types = UnitTypes::shipped();
    assert_eq!(
        UnitTypes::load(Path::new("assets/units.toml")).unwrap(),
        types
    );
    let mut names = Vec::new();
    for entry in std::fs::read_dir("scenarios").unwrap() {
        let path = entry.unwrap().path();
        if path.is_dir() {
            // scenarios/smac/: SMAC's maps, checked in tests/smac.rs.
            continue;
        }
        let scenario = Scenario::load(&path, &types).unwrap_or_else(|e| panic!("{e}"));
        assert!(
            [720, 1440].contains(&scenario.time_limit),
            "{}",
            scenario.name
        );
        let embedded = resolve_scenario(&scenario.name, &types).unwrap();
        assert_eq!(
            Scenario {
                origin: String::new(),
                ..embedded
            },
            Scenario {
                origin: String::new(),
                ..scenario.clone()
            }
        );
        names.push(scenario.name);
    }
    names.sort();
    let mut shipped: Vec<String> = SHIPPED_SCENARIOS
        .iter()
        .map(|(n, _)| n.to_string())
        .collect();
    shipped.sort();
    assert_eq!(names, shipped);
    assert_eq!(names.len(), 33);
    let multi = resolve_scenario("4-32m", &types).unwrap();
    assert_eq!(multi.player.count, Count::Range { min: 4, max: 32 });
    let stalkers = resolve_scenario("8s", &types).unwrap();
    assert_eq!(stalkers.features.shield_thresholds, vec![20.0, 40.0, 60.0]);
}

#[test]
fn the_good_file_is_good() {
    let s = parse(GOOD).unwrap();
    assert_eq!((s.screen_size, s.step_mul, s.camera_width), (84, 8, 24.0));
}

#[test]
fn syntax_error_names_line() {
    expect_error("width = 22", "width = = 22", "width", "");
}

#[test]
fn an_unknown_unit_type_is_named_beside_the_known_ones() {
    expect_error(
        "unit = \"Marine\"",
        "unit = \"Marin\"",
        "player.unit",
        "unknown unit type `Marin`",
    );
}

#[test]
fn mixed_armies_name_their_groups_and_take_fixed_counts() {
    let mixed = "count = 8\nthen = [{ unit = \"Zealot\", count = 3 }]";
    let army = parse(&GOOD.replacen("count = 8", mixed, 1)).unwrap().player;
    assert_eq!(
        (
            army.max_units(),
            army.roster(8).last().unwrap().name.as_str()
        ),
        (11, "Zealot")
    );
    expect_error(
        "count = 8",
        "then = [{ unit = \"Zeal\", count = 3 }]\ncount = 8",
        "player.then.unit",
        "unknown unit type `Zeal`",
    );
    expect_error(
        "count = 8",
        "count = { min = 4, max = 8 }\nthen = [{ unit = \"Zealot\", count = 3 }]",
        "player.count",
        "not allowed in a mixed army",
    );
}

#[test]
fn spawn_points_are_one_per_army_or_one_per_group() {
    let two_groups = "count = 8\nthen = [{ unit = \"Marine\", count = 1 }]";
    let text = |points: &str, opening: &str| {
        let armies = GOOD.replacen("count = 8", two_groups, 1);
        format!("{armies}\n[spawn]\npoints = {points}\n\n[opening]\nattack_move_to = {opening}\n")
    };
    let with = |points: &str, opening: &str| parse(&text(points, opening));
    let s = with(
        "[[[2, 2], [6, 2]], [18, 8]]",
        "{ between = [[2, 2], [6, 2]] }",
    )
    .unwrap();
    assert_eq!(
        s.spawn.points,
        Some([vec![[2.0, 2.0], [6.0, 2.0]], vec![[18.0, 8.0]]])
    );
    let three = "[[[2, 2], [6, 2], [4, 4]], [18, 8]]";
    let err = with(three, "[2, 2]").unwrap_err();
    let line = text(three, "[2, 2]")
        .lines()
        .position(|l| l.starts_with("points"))
        .unwrap()
        + 1;
    assert_eq!((err.line, err.field.as_str()), (line, "spawn.points"));
    assert!(err.message.contains("2 groups and 3 points"), "{err}");
    let err = with("[[2, 2], [18, 8]]", "{ between = [[2, 2], [60, 2]] }").unwrap_err();
    assert_eq!(err.field, "opening.attack_move_to", "{err}");
    assert!(
        err.message
            .contains("[60.0, 2.0] is not on the 22 x 16 map"),
        "{err}"
    );
}

#[test]
fn a_wrong_type_for_a_number_names_the_field() {
    expect_error("height = 16", "height = \"tall\"", "height", "");
}

#[test]
fn impossible_values_are_refused_with_file_line_and_field() {
    expect_error(
        "width = 22",
        "width = -22",
        "map.width",
        "must be greater than 0",
    );
    expect_error(
        "time_limit_game_s = 45",
        "time_limit_game_s = 0",
        "time_limit_game_s",
        "must be",
    );
    expect_error("count = 8", "count = 0", "player.count", "at least 1");
    expect_error(
        "count = 8",
        "count = { min = 9, max = 4 }",
        "player.count",
        "min <= max",
    );
    expect_error(
        "hp_thresholds = [15, 30]",
        "hp_thresholds = [30, 15]",
        "features.hp_thresholds",
        "increasing",
    );
}

#[test]
fn counts_that_cannot_fit_on_the_map() {
    expect_error("count = 8", "count = 200", "player.count", "cannot fit");
}

#[test]
fn unknown_and_missing_fields_are_named() {
    expect_error("width = 22", "widht = 22", "widht", "unknown field");
    let missing = GOOD.replace("time_limit_game_s = 45\n", "");
    let err = parse(&missing).unwrap_err();
    assert_eq!(err.field, "time_limit_game_s", "{err}");
    assert!(
        err.message.contains("missing field") && err.line >= 1,
        "{err}"
    );
}

const MARINE: &str = r#"
[[unit]]
name = "Marine"
sc2_id = 48
hp = 45
attributes = ["light", "biological"]
radius = 0.375
speed = 3.15
min_scan_range = 2
help_radius = 4
help_interval_loops = 32
leash = 21
weapon = { damage = 6, cooldown_s = 0.61, range = 5 }
"#;

fn expect_unit_error(find: &str, replace: &str, field: &str, message_part: &str) {
    let text = MARINE.replacen(find, replace, 1);
    let line = text.lines().position(|l| l.contains(replace)).unwrap() + 1;
    let err = UnitTypes::parse("units.toml", &text).expect_err(replace);
    assert_eq!(
        (err.file.as_str(), err.line, err.field.as_str()),
        ("units.toml", line, field),
        "{err}"
    );
    assert!(err.message.contains(message_part), "{err}");
}

#[test]
fn unit_type_file_errors_name_file_line_and_field() {
    assert_eq!(
        UnitTypes::parse("units.toml", MARINE).unwrap().types.len(),
        1
    );
    expect_unit_error("hp = 45", "hp = -45", "hp", "greater than 0");
    expect_unit_error("speed = 3.15", "speed = 0", "speed", "greater than 0");
    expect_unit_error(
        "range = 5 }",
        "range = -1 }",
        "weapon.range",
        "greater than 0",
    );
    expect_unit_error("\"light\"", "\"lite\"", "attributes", "unknown variant");
    expect_unit_error(
        "min_scan_range = 2",
        "min_scan_range = -2",
        "min_scan_range",
        "at least 0",
    );
    expect_unit_error(
        "help_interval_loops = 32",
        "help_interval_loops = 0",
        "help_interval_loops",
        "between 1 and 100000",
    );
    expect_unit_error("leash = 21", "leash = 0", "leash", "greater than 0");
    let twice = format!("{MARINE}{MARINE}");
    let err = UnitTypes::parse("units.toml", &twice).unwrap_err();
    assert!(
        err.message.contains("defined twice") && err.line > 10,
        "{err}"
    );
}

#[test]
fn missing_file_is_an_error_not_a_panic() {
    let err = Scenario::load(Path::new("no/such/file.toml"), &UnitTypes::shipped()).unwrap_err();
    assert!(
        err.file.contains("no/such/file.toml") && err.message.contains("cannot read"),
        "{err}"
    );
    let err = resolve_scenario("no-such-scenario", &UnitTypes::shipped()).unwrap_err();
    assert!(err.message.contains("shipped: 4m"), "{err}");
}

#[test]
fn mechanics_can_be_switched_off_in_the_file() {
    use skirmish::scenario::Mechanics;
    assert_eq!(parse(GOOD).unwrap().mechanics, Mechanics::default());
    let text = format!("{GOOD}\n[mechanics]\ngroup_orders = false\nleash = false\n");
    let m = parse(&text).unwrap().mechanics;
    assert!(!m.group_orders && !m.leash && m.scan_range && m.call_for_help);
    let text = format!("{GOOD}\n[mechanics]\nleashes = false\n");
    let line = text.lines().position(|l| l.starts_with("leashes")).unwrap() + 1;
    let err = parse(&text).unwrap_err();
    assert_eq!((err.line, err.field.as_str()), (line, "leashes"), "{err}");
    assert!(err.message.contains("unknown field"), "{err}");
}
