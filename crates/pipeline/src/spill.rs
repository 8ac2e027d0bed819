//! Fixed-size records kept in a temporary file instead of memory: what lets `monitor` and
//! `compare`, whose summaries take several passes over every line of sight of every epoch,
//! keep their memory flat in file length.
//!
//! The file is unlinked as soon as it is created (on Unix it lives as long as the handle), so an
//! interrupted run leaves nothing behind.

use std::fs::File;
use std::io::{BufReader, BufWriter, Read, Seek, SeekFrom, Write};
use std::path::PathBuf;
use std::sync::atomic::{AtomicU64, Ordering};

use anyhow::Context;

/// Spills created by this process (for unique names).
static CREATED: AtomicU64 = AtomicU64::new(0);

/// A temporary file of `N`-byte records, written once, then read any number of times.
pub struct Spill<const N: usize> {
    path: PathBuf,
    writer: BufWriter<File>,
    records: u64,
}

impl<const N: usize> Spill<N> {
    /// A new empty spill in the system's temporary folder.
    pub fn new() -> anyhow::Result<Spill<N>> {
        let path = std::env::temp_dir().join(format!(
            ".pvt-app-{}-{}.spill",
            std::process::id(),
            CREATED.fetch_add(1, Ordering::Relaxed)
        ));
        let file = File::options()
            .read(true)
            .write(true)
            .create_new(true)
            .open(&path)
            .with_context(|| format!("creating the temporary file {}", path.display()))?;
        // Unix keeps the data while the handle is open; elsewhere Drop removes it.
        let _ = std::fs::remove_file(&path);
        Ok(Spill {
            path,
            writer: BufWriter::with_capacity(1 << 14, file),
            records: 0,
        })
    }

    /// Appends one record.
    pub fn push(&mut self, record: &[u8; N]) -> anyhow::Result<()> {
        self.writer
            .write_all(record)
            .with_context(|| format!("writing the temporary file {}", self.path.display()))?;
        self.records += 1;
        Ok(())
    }

    /// Records written.
    #[cfg(test)]
    pub fn len(&self) -> u64 {
        self.records
    }

    /// The records from the first, in the order written.
    pub fn read(&mut self) -> anyhow::Result<SpillReader<N>> {
        let context = || format!("reading the temporary file {}", self.path.display());
        self.writer.flush().with_context(context)?;
        let mut file = self.writer.get_ref().try_clone().with_context(context)?;
        file.seek(SeekFrom::Start(0)).with_context(context)?;
        Ok(SpillReader {
            inner: BufReader::with_capacity(1 << 16, file),
            left: self.records,
        })
    }
}

impl<const N: usize> Drop for Spill<N> {
    fn drop(&mut self) {
        let _ = std::fs::remove_file(&self.path);
    }
}

/// The records of a [`Spill`], one at a time.
pub struct SpillReader<const N: usize> {
    inner: BufReader<File>,
    left: u64,
}

impl<const N: usize> Iterator for SpillReader<N> {
    type Item = anyhow::Result<[u8; N]>;

    fn next(&mut self) -> Option<Self::Item> {
        if self.left == 0 {
            return None;
        }
        self.left -= 1;
        let mut record = [0u8; N];
        Some(
            self.inner
                .read_exact(&mut record)
                .map(|()| record)
                .context("reading a temporary file back"),
        )
    }
}

/// Little-endian field packing for spill records.
pub struct Packer<'a, const N: usize> {
    buf: &'a mut [u8; N],
    at: usize,
}

impl<'a, const N: usize> Packer<'a, N> {
    /// Packs into `buf` from its start.
    pub fn new(buf: &'a mut [u8; N]) -> Packer<'a, N> {
        Packer { buf, at: 0 }
    }

    fn put(&mut self, bytes: &[u8]) {
        self.buf[self.at..self.at + bytes.len()].copy_from_slice(bytes);
        self.at += bytes.len();
    }

    /// An `f64`, bit for bit.
    pub fn f64(&mut self, v: f64) -> &mut Self {
        self.put(&v.to_bits().to_le_bytes());
        self
    }

    /// An `i64`.
    pub fn i64(&mut self, v: i64) -> &mut Self {
        self.put(&v.to_le_bytes());
        self
    }

    /// A `u64`.
    pub fn u64(&mut self, v: u64) -> &mut Self {
        self.put(&v.to_le_bytes());
        self
    }

    /// A `u32`.
    pub fn u32(&mut self, v: u32) -> &mut Self {
        self.put(&v.to_le_bytes());
        self
    }

    /// A byte.
    pub fn u8(&mut self, v: u8) -> &mut Self {
        self.put(&[v]);
        self
    }
}

/// Reads back what a [`Packer`] wrote, in the same order.
pub struct Unpacker<'a, const N: usize> {
    buf: &'a [u8; N],
    at: usize,
}

impl<'a, const N: usize> Unpacker<'a, N> {
    /// Reads `buf` from its start.
    pub fn new(buf: &'a [u8; N]) -> Unpacker<'a, N> {
        Unpacker { buf, at: 0 }
    }

    fn take<const K: usize>(&mut self) -> [u8; K] {
        let mut out = [0u8; K];
        out.copy_from_slice(&self.buf[self.at..self.at + K]);
        self.at += K;
        out
    }

    /// An `f64`.
    pub fn f64(&mut self) -> f64 {
        f64::from_bits(u64::from_le_bytes(self.take()))
    }

    /// An `i64`.
    pub fn i64(&mut self) -> i64 {
        i64::from_le_bytes(self.take())
    }

    /// A `u64`.
    pub fn u64(&mut self) -> u64 {
        u64::from_le_bytes(self.take())
    }

    /// A `u32`.
    pub fn u32(&mut self) -> u32 {
        u32::from_le_bytes(self.take())
    }

    /// A byte.
    pub fn u8(&mut self) -> u8 {
        self.take::<1>()[0]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn records_come_back_in_order_bit_for_bit() {
        let mut s = Spill::<17>::new().expect("temporary file");
        let values = [0.1, -0.0, f64::MIN_POSITIVE, 1e300, 123_456.789];
        for (i, v) in values.iter().enumerate() {
            let mut r = [0u8; 17];
            Packer::new(&mut r).u64(i as u64).f64(*v).u8(7);
            s.push(&r).expect("write");
        }
        assert_eq!(s.len(), 5);
        for _ in 0..2 {
            let back: Vec<(u64, u64, u8)> = s
                .read()
                .expect("read")
                .map(|r| {
                    let r = r.expect("record");
                    let mut u = Unpacker::new(&r);
                    (u.u64(), u.f64().to_bits(), u.u8())
                })
                .collect();
            let want: Vec<(u64, u64, u8)> = values
                .iter()
                .enumerate()
                .map(|(i, v)| (i as u64, v.to_bits(), 7))
                .collect();
            assert_eq!(back, want);
        }
    }
}
