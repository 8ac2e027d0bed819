//! Line reading shared by the line-oriented readers (SP3, RINEX clock, Bias-SINEX).

use std::io::BufRead;

use crate::{Error, ParseError, ParseErrorKind};

/// The next line of `reader` (line ending removed) as ASCII text, any other byte read as `?`
/// (comments may hold latin-1 or UTF-8), counting lines in `number`; `None` at the end. A
/// failing stream is a `Stream` error naming the last line read. `buf` is reused between calls.
pub(crate) fn next_ascii_line<R: BufRead>(
    reader: &mut R,
    buf: &mut Vec<u8>,
    number: &mut u64,
) -> Result<Option<String>, Error> {
    buf.clear();
    let n = reader
        .read_until(b'\n', buf)
        .map_err(|e| ParseError::new(*number, ParseErrorKind::Stream(e.to_string())))?;
    if n == 0 {
        return Ok(None);
    }
    *number += 1;
    while matches!(buf.last(), Some(b'\n' | b'\r')) {
        buf.pop();
    }
    Ok(Some(
        buf.iter()
            .map(|&b| if b.is_ascii() { char::from(b) } else { '?' })
            .collect(),
    ))
}

/// The lines of a text stream as [`next_ascii_line`] reads them, with the number of the last
/// line read (1-based; 0 before the first).
pub(crate) struct Lines<R> {
    reader: R,
    buf: Vec<u8>,
    /// The number of the last line read.
    pub(crate) number: u64,
}

impl<R: BufRead> Lines<R> {
    pub(crate) fn new(reader: R) -> Lines<R> {
        Lines {
            reader,
            buf: Vec::new(),
            number: 0,
        }
    }

    /// The next line, `None` at the end.
    pub(crate) fn next(&mut self) -> Result<Option<String>, Error> {
        next_ascii_line(&mut self.reader, &mut self.buf, &mut self.number)
    }
}
