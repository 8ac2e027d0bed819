//! The crate's error type: what went wrong, and on which line.

/// An error while reading a RINEX, CRINEX or SP3 stream.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum Error {
    /// Reading the underlying stream failed.
    #[error(transparent)]
    Io(#[from] std::io::Error),
    /// The content is malformed at a line.
    #[error(transparent)]
    Parse(#[from] ParseError),
}

/// A malformed record, with the 1-based line where it was found.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("line {line}: {kind}")]
#[non_exhaustive]
pub struct ParseError {
    /// 1-based line number in the (decoded) text.
    pub line: u64,
    /// What is wrong.
    pub kind: ParseErrorKind,
}

/// What is wrong with a record.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum ParseErrorKind {
    /// The file is empty or ends before the header does.
    #[error("file ends before END OF HEADER")]
    MissingHeaderEnd,
    /// The first line is not a RINEX/CRINEX/SP3 version line of a known kind.
    #[error("not a supported file: {0}")]
    UnsupportedFormat(String),
    /// A header record is malformed.
    #[error("header record {label:?}: {problem}")]
    BadHeader {
        /// The header label (columns 61-80).
        label: String,
        /// What is wrong with it.
        problem: String,
    },
    /// A data record is malformed.
    #[error("{0}")]
    BadRecord(String),
    /// A field could not be read as a number.
    #[error("{field}: cannot read {text:?} as a number")]
    BadNumber {
        /// Which field.
        field: &'static str,
        /// The text found.
        text: String,
    },
    /// The stream ended in the middle of a record.
    #[error("file ends inside a record: {0}")]
    Truncated(String),
    /// The underlying stream failed after this line (corrupt or cut gzip, read error): the
    /// message of the I/O error.
    #[error("cannot read past this line: {0}")]
    Stream(String),
}

impl ParseError {
    /// A parse error at `line`.
    pub fn new(line: u64, kind: ParseErrorKind) -> ParseError {
        ParseError { line, kind }
    }
}

/// A header record `label` at `line` that cannot be used, and why (the readers' one form).
pub(crate) fn bad_header(line: u64, label: &str, problem: impl Into<String>) -> Error {
    ParseError::new(
        line,
        ParseErrorKind::BadHeader {
            label: label.to_string(),
            problem: problem.into(),
        },
    )
    .into()
}

/// A file (or version) this reader does not read, seen at `line`.
pub(crate) fn unsupported(line: u64, what: String) -> Error {
    ParseError::new(line, ParseErrorKind::UnsupportedFormat(what)).into()
}
