//! The key-value metadata every output file carries: `phcf.version`, `phcf.scenario`,
//! `phcf.seed`, `phcf.replicas`, `phcf.shard`.

use std::collections::BTreeMap;

use crate::OutputError;

/// Key of [`Metadata::version`].
pub const KEY_VERSION: &str = "phcf.version";
/// Key of [`Metadata::scenario`].
pub const KEY_SCENARIO: &str = "phcf.scenario";
/// Key of [`Metadata::seed`].
pub const KEY_SEED: &str = "phcf.seed";
/// Key of [`Metadata::replicas`].
pub const KEY_REPLICAS: &str = "phcf.replicas";
/// Key of [`Metadata::shard`].
pub const KEY_SHARD: &str = "phcf.shard";

const RESERVED: [&str; 5] = [KEY_VERSION, KEY_SCENARIO, KEY_SEED, KEY_REPLICAS, KEY_SHARD];

/// The provenance of an output file, stored as its key-value metadata.
#[derive(Debug, Clone, PartialEq, Eq, Default)]
pub struct Metadata {
    /// The version of the program that wrote the file (`phcf.version`).
    pub version: String,
    /// The resolved scenario, as TOML text (`phcf.scenario`).
    pub scenario: String,
    /// The master seed (`phcf.seed`, decimal).
    pub seed: u64,
    /// The number of replicas (`phcf.replicas`, decimal).
    pub replicas: u64,
    /// Which shard of the replicas the file covers (`phcf.shard`).
    pub shard: String,
    /// Further entries, stored under their keys verbatim.
    pub extra: BTreeMap<String, String>,
}

impl Metadata {
    /// The key-value map: the five `phcf.*` keys plus [`Metadata::extra`] verbatim. A key of
    /// `extra` that collides with a `phcf.*` key is overridden by the field.
    pub fn to_map(&self) -> BTreeMap<String, String> {
        let mut map = self.extra.clone();
        map.insert(KEY_VERSION.into(), self.version.clone());
        map.insert(KEY_SCENARIO.into(), self.scenario.clone());
        map.insert(KEY_SEED.into(), self.seed.to_string());
        map.insert(KEY_REPLICAS.into(), self.replicas.to_string());
        map.insert(KEY_SHARD.into(), self.shard.clone());
        map
    }

    /// Parses a map written by [`Metadata::to_map`]; every key other than the five `phcf.*`
    /// keys goes to [`Metadata::extra`]. Errors name the missing or unparsable key.
    pub fn from_map(map: &BTreeMap<String, String>) -> Result<Metadata, OutputError> {
        let get = |key: &str| {
            map.get(key).ok_or_else(|| OutputError::MissingKey { key: key.to_string() })
        };
        let parse_u64 = |key: &str| {
            let value = get(key)?;
            value.parse::<u64>().map_err(|e| OutputError::BadValue {
                key: key.to_string(),
                value: value.clone(),
                reason: format!("not a decimal u64 ({e})"),
            })
        };
        Ok(Metadata {
            version: get(KEY_VERSION)?.clone(),
            scenario: get(KEY_SCENARIO)?.clone(),
            seed: parse_u64(KEY_SEED)?,
            replicas: parse_u64(KEY_REPLICAS)?,
            shard: get(KEY_SHARD)?.clone(),
            extra: map
                .iter()
                .filter(|(k, _)| !RESERVED.contains(&k.as_str()))
                .map(|(k, v)| (k.clone(), v.clone()))
                .collect(),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ErrorKind;

    fn sample() -> Metadata {
        Metadata {
            version: "0.1.0".into(),
            scenario: "[model]\nvehicles = 20\n".into(),
            seed: u64::MAX,
            replicas: 1000,
            shard: "3/8".into(),
            extra: BTreeMap::from([("phcf.git".into(), "abc123".into())]),
        }
    }

    #[test]
    fn to_map_has_the_design_keys() {
        let map = sample().to_map();
        let keys: Vec<&str> = map.keys().map(String::as_str).collect();
        assert_eq!(
            keys,
            [
                "phcf.git",
                "phcf.replicas",
                "phcf.scenario",
                "phcf.seed",
                "phcf.shard",
                "phcf.version"
            ]
        );
        assert_eq!(map["phcf.seed"], "18446744073709551615");
        assert_eq!(map["phcf.replicas"], "1000");
    }

    #[test]
    fn from_map_inverts_to_map() {
        assert_eq!(Metadata::from_map(&sample().to_map()).unwrap(), sample());
    }

    #[test]
    fn from_map_names_the_missing_key() {
        let mut map = sample().to_map();
        map.remove("phcf.shard");
        let e = Metadata::from_map(&map).unwrap_err();
        assert_eq!(e.kind(), ErrorKind::Metadata);
        assert_eq!(e.to_string(), "metadata key `phcf.shard` is missing");
    }

    #[test]
    fn from_map_names_the_bad_key() {
        let mut map = sample().to_map();
        map.insert("phcf.replicas".into(), "-1".into());
        let e = Metadata::from_map(&map).unwrap_err();
        assert_eq!(e.kind(), ErrorKind::Metadata);
        assert!(e.to_string().starts_with("metadata key `phcf.replicas` = \"-1\""), "{e}");
    }
}
