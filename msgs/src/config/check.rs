//! What every check of a configuration file shares: the error that names
//! the file, the field and the value, reading and parsing TOML with the
//! dotted path of a failing field, and the value checks.

use serde::de::DeserializeOwned;
use std::fmt;
use std::path::{Path, PathBuf};

/// Why a configuration could not be used. Every variant names the file.
#[derive(Debug, thiserror::Error)]
pub enum ConfigError {
    /// The file could not be read (missing, unreadable).
    #[error("{}: cannot read file: {source}", file.display())]
    Io {
        file: PathBuf,
        #[source]
        source: std::io::Error,
    },
    /// The file is not valid TOML.
    #[error("{}: invalid TOML: {reason}", file.display())]
    Syntax { file: PathBuf, reason: String },
    /// A field is unknown, missing or of the wrong type.
    #[error("{}: field `{field}`: {reason}", file.display())]
    Parse {
        file: PathBuf,
        field: String,
        reason: String,
    },
    /// A field parsed but its value is not acceptable.
    #[error("{}: field `{field}` = {value}: {reason}", file.display())]
    Value {
        file: PathBuf,
        field: String,
        value: String,
        reason: String,
    },
}

pub fn read(path: &Path) -> Result<String, ConfigError> {
    std::fs::read_to_string(path).map_err(|source| ConfigError::Io {
        file: path.to_path_buf(),
        source,
    })
}

/// Parses TOML into `T`, reporting the dotted path of the failing field.
pub fn parse_toml<T: DeserializeOwned>(text: &str, file: &Path) -> Result<T, ConfigError> {
    let line_of = |e: &toml::de::Error| {
        e.span()
            .map(|s| {
                let line = text[..s.start.min(text.len())].matches('\n').count() + 1;
                format!(" (line {line})")
            })
            .unwrap_or_default()
    };
    let one_line = |m: &str| m.split_whitespace().collect::<Vec<_>>().join(" ");
    // Syntax first, so a typo is never reported as a field problem.
    if let Err(e) = text.parse::<toml::Table>() {
        return Err(ConfigError::Syntax {
            file: file.to_path_buf(),
            reason: format!("{}{}", one_line(e.message()), line_of(&e)),
        });
    }
    serde_path_to_error::deserialize(toml::Deserializer::new(text)).map_err(|e| {
        let path = e.path().to_string();
        let inner = e.into_inner();
        let msg = one_line(inner.message());
        let field = if path != "." {
            path
        } else if let Some(name) = msg
            .strip_prefix("missing field `")
            .and_then(|r| r.split('`').next())
        {
            name.to_string()
        } else {
            "(top level)".to_string()
        };
        ConfigError::Parse {
            file: file.to_path_buf(),
            field,
            reason: format!("{msg}{}", line_of(&inner)),
        }
    })
}

/// Collects value checks for one file.
pub struct Checker<'a> {
    pub file: &'a Path,
}

impl Checker<'_> {
    pub fn fail(&self, field: &str, value: impl fmt::Display, reason: &str) -> ConfigError {
        ConfigError::Value {
            file: self.file.to_path_buf(),
            field: field.to_string(),
            value: value.to_string(),
            reason: reason.to_string(),
        }
    }
    pub fn finite(&self, field: &str, v: f64) -> Result<(), ConfigError> {
        if v.is_finite() {
            Ok(())
        } else {
            Err(self.fail(field, v, "must be a finite number"))
        }
    }
    pub fn positive(&self, field: &str, v: f64) -> Result<(), ConfigError> {
        self.finite(field, v)?;
        if v > 0.0 {
            Ok(())
        } else {
            Err(self.fail(field, v, "must be greater than zero"))
        }
    }
    pub fn non_negative(&self, field: &str, v: f64) -> Result<(), ConfigError> {
        self.finite(field, v)?;
        if v >= 0.0 {
            Ok(())
        } else {
            Err(self.fail(field, v, "must not be negative"))
        }
    }
    pub fn table(&self, field: &str, v: &[f64], len: usize, min: f64) -> Result<(), ConfigError> {
        if v.len() != len {
            return Err(self.fail(
                field,
                format!("{} entries", v.len()),
                &format!(
                    "station tables must all have the same length ({len}, as the first table)"
                ),
            ));
        }
        for (i, x) in v.iter().enumerate() {
            let f = format!("{field}[{i}]");
            self.finite(&f, *x)?;
            if *x < min {
                return Err(self.fail(&f, x, "must not be negative"));
            }
        }
        Ok(())
    }
    pub fn increasing(&self, field: &str, v: &[f64]) -> Result<(), ConfigError> {
        for i in 1..v.len() {
            if v[i].partial_cmp(&v[i - 1]) != Some(std::cmp::Ordering::Greater) {
                return Err(self.fail(&format!("{field}[{i}]"), v[i], "must increase strictly"));
            }
        }
        Ok(())
    }
}
