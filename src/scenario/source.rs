//! Error reporting for asset files: every problem names the file, the line and the field.

use std::ops::Range;

use serde::de::DeserializeOwned;

/// A problem with an asset file, located as precisely as the file allows.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub struct AssetError {
    pub file: String,
    /// 1-based; 0 when the problem is not tied to a place in the file (e.g. it cannot be read).
    pub line: usize,
    pub column: usize,
    pub field: String,
    pub message: String,
}

impl std::fmt::Display for AssetError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        if self.line == 0 {
            write!(f, "{}: {}", self.file, self.message)
        } else {
            write!(
                f,
                "{}:{}:{}: field `{}`: {}",
                self.file, self.line, self.column, self.field, self.message
            )
        }
    }
}

/// The text of one asset file plus its name, for parsing and for locating errors.
pub(crate) struct Source<'a> {
    pub file: &'a str,
    pub text: &'a str,
}

impl<'a> Source<'a> {
    pub fn new(file: &'a str, text: &'a str) -> Self {
        Self { file, text }
    }

    pub fn error(&self, span: Range<usize>, field: &str, message: impl Into<String>) -> AssetError {
        let (line, column) = self.line_column(span.start);
        AssetError {
            file: self.file.to_string(),
            line,
            column,
            field: field.to_string(),
            message: message.into(),
        }
    }

    /// An error about the file as a whole (no single place to point at).
    pub fn file_error(&self, field: &str, message: impl Into<String>) -> AssetError {
        AssetError {
            file: self.file.to_string(),
            line: 0,
            column: 0,
            field: field.to_string(),
            message: message.into(),
        }
    }

    pub fn parse<T: DeserializeOwned>(&self) -> Result<T, AssetError> {
        toml::from_str(self.text).map_err(|e| {
            let span = e.span().unwrap_or(0..0);
            let message = e.message().trim().to_string();
            let field = backticked(&message)
                .or_else(|| self.key_at(span.start))
                .unwrap_or_else(|| "?".to_string());
            self.error(span, &field, message)
        })
    }

    fn line_column(&self, offset: usize) -> (usize, usize) {
        let offset = offset.min(self.text.len());
        let before = &self.text[..offset];
        let line = before.matches('\n').count() + 1;
        let column = before.len() - before.rfind('\n').map_or(0, |i| i + 1) + 1;
        (line, column)
    }

    /// The key written on the line that holds `offset` (`key = value`), or a table header.
    fn key_at(&self, offset: usize) -> Option<String> {
        let offset = offset.min(self.text.len());
        let start = self.text[..offset].rfind('\n').map_or(0, |i| i + 1);
        let end = self.text[offset..]
            .find('\n')
            .map_or(self.text.len(), |i| offset + i);
        let line = self.text[start..end].trim();
        if let Some((key, _)) = line.split_once('=') {
            return Some(key.trim().to_string());
        }
        let header = line.trim_matches(|c| c == '[' || c == ']').trim();
        (!header.is_empty()).then(|| header.to_string())
    }
}

/// serde names a missing or unknown field in backticks ("missing field `hp`").
fn backticked(message: &str) -> Option<String> {
    let start = message.find("field `")? + "field `".len();
    let len = message[start..].find('`')?;
    Some(message[start..start + len].to_string())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_source_locates_lines_and_keys() {
        let source = Source::new("f.toml", "a = 1\nbee = 2\n[table]\n");
        let e = source.error(8..9, "bee", "bad");
        assert_eq!((e.line, e.column), (2, 3));
        assert_eq!(source.key_at(8).as_deref(), Some("bee"));
        assert_eq!(source.key_at(15).as_deref(), Some("table"));
        assert_eq!(backticked("missing field `hp`").as_deref(), Some("hp"));
    }
}
