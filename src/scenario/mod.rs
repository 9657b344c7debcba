//! Scenario files: TOML → typed, validated, profile-resolved [`Scenario`], and its digest.

mod load;
mod locate;
mod peg;
mod resolve;
mod types;
mod validate;

pub use load::{ModelCheck, PROFILES_KEY, declared_profiles, load_file, load_str, load_str_with, read_text};
pub use locate::line_column;
pub use peg::PegParams;
pub use resolve::{Leaf, Names, PolicyId, ResolvedTree, Row, TreeId};
pub use types::*;
pub use validate::{Invalid, increasing, limits};

impl Scenario {
    /// The resolved scenario as TOML: what `tenon check` prints and the run log stores.
    pub fn to_toml(&self) -> String {
        toml::to_string(self).expect("a scenario always serialises")
    }

    /// blake3 of the canonical bytes of the resolved scenario.
    pub fn digest(&self) -> String {
        crate::codec::digest(self)
    }
}
