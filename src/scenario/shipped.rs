//! The scenarios shipped in `scenarios/`, and how a command-line argument names one.

use std::path::Path;

use super::definition::Scenario;
use super::source::AssetError;
use super::unit_types::UnitTypes;

/// Scenario files shipped in `scenarios/`, embedded so the binary runs from anywhere: the
/// reference work's maps, each also as its `_preselect` variant (the army selected at the
/// start), but the mixed-size `4-32m`, which has none.
pub const SHIPPED_SCENARIOS: [(&str, &str); 33] = [
    ("4m", include_str!("../../scenarios/4m.toml")),
    ("8m", include_str!("../../scenarios/8m.toml")),
    ("16m", include_str!("../../scenarios/16m.toml")),
    ("32m", include_str!("../../scenarios/32m.toml")),
    ("4-32m", include_str!("../../scenarios/4-32m.toml")),
    ("4s", include_str!("../../scenarios/4s.toml")),
    ("8s", include_str!("../../scenarios/8s.toml")),
    ("16s", include_str!("../../scenarios/16s.toml")),
    ("32s", include_str!("../../scenarios/32s.toml")),
    ("4h", include_str!("../../scenarios/4h.toml")),
    ("8h", include_str!("../../scenarios/8h.toml")),
    ("16h", include_str!("../../scenarios/16h.toml")),
    ("32h", include_str!("../../scenarios/32h.toml")),
    ("4z", include_str!("../../scenarios/4z.toml")),
    ("8z", include_str!("../../scenarios/8z.toml")),
    ("16z", include_str!("../../scenarios/16z.toml")),
    ("32z", include_str!("../../scenarios/32z.toml")),
    (
        "4m_preselect",
        include_str!("../../scenarios/4m_preselect.toml"),
    ),
    (
        "8m_preselect",
        include_str!("../../scenarios/8m_preselect.toml"),
    ),
    (
        "16m_preselect",
        include_str!("../../scenarios/16m_preselect.toml"),
    ),
    (
        "32m_preselect",
        include_str!("../../scenarios/32m_preselect.toml"),
    ),
    (
        "4s_preselect",
        include_str!("../../scenarios/4s_preselect.toml"),
    ),
    (
        "8s_preselect",
        include_str!("../../scenarios/8s_preselect.toml"),
    ),
    (
        "16s_preselect",
        include_str!("../../scenarios/16s_preselect.toml"),
    ),
    (
        "32s_preselect",
        include_str!("../../scenarios/32s_preselect.toml"),
    ),
    (
        "4h_preselect",
        include_str!("../../scenarios/4h_preselect.toml"),
    ),
    (
        "8h_preselect",
        include_str!("../../scenarios/8h_preselect.toml"),
    ),
    (
        "16h_preselect",
        include_str!("../../scenarios/16h_preselect.toml"),
    ),
    (
        "32h_preselect",
        include_str!("../../scenarios/32h_preselect.toml"),
    ),
    (
        "4z_preselect",
        include_str!("../../scenarios/4z_preselect.toml"),
    ),
    (
        "8z_preselect",
        include_str!("../../scenarios/8z_preselect.toml"),
    ),
    (
        "16z_preselect",
        include_str!("../../scenarios/16z_preselect.toml"),
    ),
    (
        "32z_preselect",
        include_str!("../../scenarios/32z_preselect.toml"),
    ),
];

/// Resolves a scenario argument: a path to a file, or the name of a shipped scenario.
pub fn resolve_scenario(arg: &str, unit_types: &UnitTypes) -> Result<Scenario, AssetError> {
    let path = Path::new(arg);
    if path.exists() {
        return Scenario::load(path, unit_types);
    }
    match SHIPPED_SCENARIOS.iter().find(|(name, _)| *name == arg) {
        Some((name, text)) => Scenario::parse(&format!("scenarios/{name}.toml"), text, unit_types),
        None => Err(AssetError {
            file: arg.to_string(),
            line: 0,
            column: 0,
            field: "-".into(),
            message: format!(
                "no such file, and not a shipped scenario (shipped: {})",
                SHIPPED_SCENARIOS
                    .iter()
                    .map(|(n, _)| *n)
                    .collect::<Vec<_>>()
                    .join(", ")
            ),
        }),
    }
}

/// Scenario arguments with `all` replaced by the 16 fixed-size shipped scenarios (every
/// shipped one but the mixed-size `4-32m` and the `_preselect` variants).
pub fn expand_all(args: &[String]) -> Vec<String> {
    let mut out = Vec::new();
    for arg in args {
        if arg == "all" {
            out.extend(
                SHIPPED_SCENARIOS
                    .iter()
                    .filter(|(name, _)| *name != "4-32m" && !name.ends_with("_preselect"))
                    .map(|(name, _)| name.to_string()),
            );
        } else {
            out.push(arg.clone());
        }
    }
    out
}
