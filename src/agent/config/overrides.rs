//! A TOML file laid over a preset, one key at a time, each error located at its key.

use std::ops::Range;
use std::path::Path;

use toml::map::Map;

use super::TrainConfig;
use crate::scenario::AssetError;
use crate::scenario::source::Source;

impl TrainConfig {
    /// The named preset, with the TOML file at `overrides` laid over it if given.
    pub fn resolve(preset: &str, overrides: Option<&Path>) -> anyhow::Result<Self> {
        let config = Self::preset(preset)?;
        Ok(match overrides {
            Some(path) => Self::from_file(&config, path)?,
            None => config,
        })
    }

    /// The preset with the values the TOML file at `path` sets laid over it. Every key
    /// the file has must exist and have the right type; errors name the file, line and field.
    pub fn from_file(base: &Self, path: &Path) -> Result<Self, AssetError> {
        let file = path.display().to_string();
        let text = std::fs::read_to_string(path)
            .map_err(|e| Source::new(&file, "").file_error("", format!("cannot read: {e}")))?;
        Self::from_toml(base, &text, &file)
    }

    pub fn from_toml(base: &Self, text: &str, file: &str) -> Result<Self, AssetError> {
        let source = Source::new(file, text);
        let overrides: toml::Table = source.parse()?;
        let spans = toml::de::DeTable::parse(text)
            .map_err(|e| source.error(e.span().unwrap_or(0..0), "?", e.message().trim()))?;
        base.with_overrides(&overrides).map_err(|(field, message)| {
            match find(spans.get_ref(), &field) {
                Some(span) => source.error(span, &field, message),
                None => source.file_error(&field, message),
            }
        })
    }

    /// This configuration with the values of `overrides` (a table shaped like the config)
    /// laid over it, one key at a time so that a wrong one is named: Err((field, why)).
    pub fn with_overrides(&self, overrides: &toml::Table) -> Result<Self, (String, String)> {
        let mut merged = toml::Table::try_from(self).expect("a config serialises");
        let values = leaves(overrides, &[], &|key, value| {
            let entry = match value.as_table() {
                Some(table) => Entry::Table(table),
                None => Entry::Leaf(value),
            };
            (key.clone(), entry)
        });
        for (path, value) in values {
            let field = path.join(".");
            if !set(&mut merged, &path, value.clone()) {
                return Err((field, "unknown field".into()));
            }
            if let Err(e) = merged.clone().try_into::<Self>() {
                return Err((field, e.message().trim().to_string()));
            }
        }
        let config: Self = merged.try_into().expect("checked key by key");
        config.check()?;
        Ok(config)
    }
}

/// What the leaf walker finds under a key: a table to walk into, or a leaf.
enum Entry<'a, T, L> {
    Table(&'a T),
    Leaf(L),
}

/// Every non-table value under `table`, depth first in the table's order, with its path of
/// keys and what `entry` makes of it. One walk serves the plain table whose values are laid
/// over the config and the spanned one that locates errors.
fn leaves<'a, K, V, L>(
    table: &'a Map<K, V>,
    prefix: &[String],
    entry: &impl Fn(&'a K, &'a V) -> (String, Entry<'a, Map<K, V>, L>),
) -> Vec<(Vec<String>, L)> {
    let mut out = Vec::new();
    for (key, value) in table {
        let (name, found) = entry(key, value);
        let mut path = prefix.to_vec();
        path.push(name);
        match found {
            Entry::Table(inner) => out.extend(leaves(inner, &path, entry)),
            Entry::Leaf(leaf) => out.push((path, leaf)),
        }
    }
    out
}

/// The span of the first key in the file under `field` (or `field` itself).
fn find(table: &toml::de::DeTable, field: &str) -> Option<Range<usize>> {
    let spans = leaves(table, &[], &|key, value| {
        let entry = match value.get_ref().as_table() {
            Some(inner) => Entry::Table(inner),
            None => Entry::Leaf(key.span()),
        };
        (key.get_ref().to_string(), entry)
    });
    spans
        .into_iter()
        .find(|(path, _)| path.join(".").starts_with(field))
        .map(|(_, span)| span)
}

/// Sets an existing key; false if the path does not exist in `table`.
fn set(table: &mut toml::Table, path: &[String], value: toml::Value) -> bool {
    let (last, parents) = path.split_last().expect("a non-empty path");
    let mut table = table;
    for key in parents {
        match table.get_mut(key).and_then(toml::Value::as_table_mut) {
            Some(t) => table = t,
            None => return false,
        }
    }
    match table.get_mut(last) {
        Some(slot) => {
            *slot = value;
            true
        }
        None => false,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::agent::config::LossFormula;

    #[test]
    fn config_files_override_presets_and_locate_errors() {
        let base = TrainConfig::cpu();
        let config = TrainConfig::from_toml(
            &base,
            "envs = 4\n[learning]\nloss = \"pairwise_component_comparison\"\nbatch_size = 16\n",
            "run.toml",
        )
        .unwrap();
        assert_eq!(config.envs, 4);
        assert_eq!(config.learning.batch_size, 16);
        assert_eq!(
            config.learning.loss,
            LossFormula::PairwiseComponentComparison
        );
        assert_eq!(config.network, base.network);

        let error =
            TrainConfig::from_toml(&base, "[learning]\n\nbatch_size = \"big\"\n", "run.toml")
                .unwrap_err();
        assert_eq!(
            (error.file.as_str(), error.line, error.field.as_str()),
            ("run.toml", 3, "learning.batch_size")
        );
        let error = TrainConfig::from_toml(&base, "[replay]\nsize = 3\n", "run.toml").unwrap_err();
        assert_eq!((error.line, error.field.as_str()), (2, "replay.size"));
        assert!(error.message.contains("unknown"), "{error}");
        let error = TrainConfig::from_toml(&base, "[network]\npool = 0\n", "run.toml").unwrap_err();
        assert_eq!((error.line, error.field.as_str()), (2, "network.pool"));
    }

    #[test]
    fn only_a_first_block_of_one_patch_may_stride() {
        for name in crate::agent::PRESETS {
            TrainConfig::preset(name).unwrap().check().unwrap();
        }
        let base = TrainConfig::cpu84();
        let trunk = |blocks: &str| format!("[network]\ntrunk = [{blocks}]\n");
        let fine = "{ filters = 8, kernels = [6], stride = 6 }, { filters = 8, kernels = [3] }";
        let config = TrainConfig::from_toml(&base, &trunk(fine), "run.toml").unwrap();
        assert_eq!(
            (config.network.patch(), config.network.trunk_size()),
            (6, 14)
        );
        for (blocks, why) in [
            (
                "{ filters = 8, kernels = [4], stride = 4 }, { filters = 8, kernels = [3], stride = 3 }",
                "only the first",
            ),
            (
                "{ filters = 8, kernels = [8], stride = 4 }",
                "one kernel size of its stride",
            ),
            (
                "{ filters = 8, kernels = [4, 3], stride = 4 }",
                "one kernel size of its stride",
            ),
            (
                "{ filters = 8, kernels = [5], stride = 5 }",
                "must divide screen_size",
            ),
            (
                "{ filters = 8, kernels = [4], stride = 4 }, { filters = 8, kernels = [2] }",
                "odd",
            ),
            ("{ filters = 8, kernels = [1], stride = 0 }", "positive"),
        ] {
            let error = TrainConfig::from_toml(&base, &trunk(blocks), "run.toml").unwrap_err();
            assert_eq!(error.field, "network.trunk", "{blocks}");
            assert!(error.message.contains(why), "{blocks}: {error}");
        }
    }
}
