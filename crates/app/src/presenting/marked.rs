//! A generated section of a page between two marker lines, regenerated in place
//! without the rest of the page (the two learners' section, stage 4's).

use crate::store::{IoContext, Result, write_atomic};
use std::path::Path;

/// The marker lines of one section.
#[derive(Debug, Clone, Copy)]
pub struct Marks {
    /// The line before the section.
    pub begin: &'static str,
    /// The line after it.
    pub end: &'static str,
}

impl Marks {
    /// The marked section of a page's text, markers included, when it has one.
    pub fn section_of<'p>(&self, page: &'p str) -> Option<&'p str> {
        match (page.find(self.begin), page.find(self.end)) {
            (Some(a), Some(b)) if a < b => Some(&page[a..b + self.end.len()]),
            _ => None,
        }
    }

    /// `page` with `section` in place of its marked section, or after its end.
    pub fn splice(&self, page: &str, section: &str) -> String {
        match (page.find(self.begin), page.find(self.end)) {
            (Some(a), Some(b)) if a < b => {
                let after = page[b + self.end.len()..].trim_start_matches('\n');
                format!("{}{section}{after}", &page[..a])
            }
            _ => format!("{}\n\n{section}", page.trim_end_matches('\n')),
        }
    }

    /// Writes `section` (markers included) into the page file, in place of the one
    /// there, or appended.
    pub fn put(&self, page: &Path, section: &str) -> Result<()> {
        let old = std::fs::read_to_string(page).at("cannot read", page)?;
        Ok(write_atomic(page, self.splice(&old, section).as_bytes())?)
    }
}
