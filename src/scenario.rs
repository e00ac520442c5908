//! Scenario files (TOML): loading, `--set` overrides and validation.
