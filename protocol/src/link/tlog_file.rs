//! The `.tlog` file: records appended through a buffer, flushed on shutdown.
//!
//! Writes are synchronous into an in-memory buffer (a record is a few dozen bytes; the buffer
//! reaches the disk in 64 KiB chunks), so `Link::recv` stays cancel-safe. A write error is
//! reported once and turns logging off rather than stopping the vehicle.

use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};

use anyhow::Context;

#[derive(Debug)]
pub(crate) struct TlogFile {
    path: PathBuf,
    out: Option<BufWriter<File>>,
    errors: u64,
    records: u64,
}

impl TlogFile {
    pub(crate) fn create(path: &Path) -> anyhow::Result<TlogFile> {
        let file = File::create(path)
            .with_context(|| format!("cannot create tlog file {}", path.display()))?;
        Ok(TlogFile {
            path: path.to_owned(),
            out: Some(BufWriter::with_capacity(64 * 1024, file)),
            errors: 0,
            records: 0,
        })
    }

    /// Append `count` records, `bytes` holding them back to back.
    pub(crate) fn write_records(&mut self, bytes: &[u8], count: u64) {
        let Some(out) = &mut self.out else {
            return;
        };
        if count == 0 {
            return;
        }
        match out.write_all(bytes) {
            Ok(()) => self.records += count,
            Err(e) => {
                tracing::error!(
                    "tlog {}: write failed, logging stops: {e}",
                    self.path.display()
                );
                self.out = None;
                self.errors += 1;
            }
        }
    }

    /// Records written so far.
    pub(crate) fn records(&self) -> u64 {
        self.records
    }

    /// Write and flush failures so far.
    pub(crate) fn errors(&self) -> u64 {
        self.errors
    }

    pub(crate) fn flush(&mut self) {
        if let Some(out) = &mut self.out
            && let Err(e) = out.flush().and_then(|()| out.get_ref().sync_data())
        {
            tracing::error!("tlog {}: flush failed: {e}", self.path.display());
            self.errors += 1;
        }
    }
}
