//! Where `live` reads its bytes: a file, stdin, a TCP server or an NTRIP 1/2 caster (a small
//! HTTP client over `std::net`: Basic authentication, chunked transfer).

use std::io::{BufRead, BufReader, Read, Write};
use std::net::{TcpStream, ToSocketAddrs};
use std::path::PathBuf;
use std::time::Duration;

use anyhow::{bail, Context};

/// A caster's refusal (no such mount point, wrong credentials): retrying would not help.
#[derive(Debug)]
pub struct Refused(pub String);

impl std::fmt::Display for Refused {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.0)
    }
}

impl std::error::Error for Refused {}

/// A parsed `--source`.
#[derive(Debug, Clone, PartialEq)]
pub enum Source {
    /// A capture file, replayed.
    File(PathBuf),
    /// Standard input.
    Stdin,
    /// A raw TCP stream.
    Tcp {
        /// Host name or address.
        host: String,
        /// Port.
        port: u16,
    },
    /// An NTRIP caster's mount point.
    Ntrip {
        /// Host name or address.
        host: String,
        /// Port.
        port: u16,
        /// Mount point (without the leading slash).
        mount: String,
        /// `user:password`, when given.
        credentials: Option<String>,
    },
}

const SOURCE_FORMS: &str =
    "valid: FILE, - (stdin), tcp://HOST:PORT, ntrip://[USER:PASS@]HOST:PORT/MOUNT";

fn host_port(text: &str, what: &str) -> anyhow::Result<(String, u16)> {
    let Some((host, port)) = text.rsplit_once(':') else {
        bail!("--source {what}: no port ({SOURCE_FORMS})");
    };
    let port: u16 = match port.parse() {
        Ok(p) if p > 0 => p,
        _ => bail!("--source {what}: port {port:?} is not 1-65535 ({SOURCE_FORMS})"),
    };
    if host.is_empty() {
        bail!("--source {what}: no host ({SOURCE_FORMS})");
    }
    Ok((host.to_string(), port))
}

impl Source {
    /// Parses `--source`.
    pub fn parse(text: &str) -> anyhow::Result<Source> {
        if text == "-" {
            return Ok(Source::Stdin);
        }
        if let Some(rest) = text.strip_prefix("tcp://") {
            let (host, port) = host_port(rest.trim_end_matches('/'), text)?;
            return Ok(Source::Tcp { host, port });
        }
        if let Some(rest) = text.strip_prefix("ntrip://") {
            let (credentials, rest) = match rest.rsplit_once('@') {
                Some((c, r)) => (Some(c.to_string()), r),
                None => (None, rest),
            };
            let Some((hp, mount)) = rest.split_once('/') else {
                bail!("--source {text}: no mount point ({SOURCE_FORMS})");
            };
            if mount.is_empty() {
                bail!("--source {text}: no mount point ({SOURCE_FORMS})");
            }
            let (host, port) = host_port(hp, text)?;
            return Ok(Source::Ntrip {
                host,
                port,
                mount: mount.to_string(),
                credentials,
            });
        }
        if text.contains("://") {
            bail!("--source {text}: unknown scheme ({SOURCE_FORMS})");
        }
        let path = PathBuf::from(text);
        if !path.is_file() {
            bail!("--source {text}: no such file ({SOURCE_FORMS})");
        }
        Ok(Source::File(path))
    }

    /// Whether the source is a network one (reconnected when it drops).
    pub fn is_network(&self) -> bool {
        matches!(self, Source::Tcp { .. } | Source::Ntrip { .. })
    }

    /// A name to show (without credentials).
    pub fn shown(&self) -> String {
        match self {
            Source::File(p) => p.display().to_string(),
            Source::Stdin => "stdin".into(),
            Source::Tcp { host, port } => format!("tcp://{host}:{port}"),
            Source::Ntrip {
                host, port, mount, ..
            } => format!("ntrip://{host}:{port}/{mount}"),
        }
    }

    /// Opens the source. Network reads time out after `read_timeout` (the caller counts a
    /// stall and may reconnect).
    pub fn open(&self, read_timeout: Duration) -> anyhow::Result<Box<dyn Read + Send>> {
        match self {
            Source::File(p) => {
                let f =
                    std::fs::File::open(p).with_context(|| format!("reading {}", p.display()))?;
                Ok(Box::new(BufReader::with_capacity(1 << 16, f)))
            }
            Source::Stdin => Ok(Box::new(std::io::stdin())),
            Source::Tcp { host, port } => Ok(Box::new(connect(host, *port, read_timeout)?)),
            Source::Ntrip {
                host,
                port,
                mount,
                credentials,
            } => ntrip(host, *port, mount, credentials.as_deref(), read_timeout),
        }
    }
}

fn connect(host: &str, port: u16, read_timeout: Duration) -> anyhow::Result<TcpStream> {
    let addrs: Vec<_> = (host, port)
        .to_socket_addrs()
        .with_context(|| format!("resolving {host}:{port}"))?
        .collect();
    let mut last = None;
    for a in addrs {
        match TcpStream::connect_timeout(&a, Duration::from_secs(10)) {
            Ok(s) => {
                s.set_read_timeout(Some(read_timeout))?;
                s.set_nodelay(true)?;
                return Ok(s);
            }
            Err(e) => last = Some(e),
        }
    }
    match last {
        Some(e) => Err(anyhow::Error::new(e).context(format!("connecting to {host}:{port}"))),
        None => bail!("connecting to {host}:{port}: no address"),
    }
}

/// Base64 (RFC 4648, with padding) of `bytes`: the HTTP Basic credentials.
pub fn base64(bytes: &[u8]) -> String {
    const ALPHABET: &[u8; 64] = b"ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
    let mut out = String::with_capacity(bytes.len().div_ceil(3) * 4);
    for chunk in bytes.chunks(3) {
        let b = [
            chunk[0],
            chunk.get(1).copied().unwrap_or(0),
            chunk.get(2).copied().unwrap_or(0),
        ];
        let n = (u32::from(b[0]) << 16) | (u32::from(b[1]) << 8) | u32::from(b[2]);
        for (i, shift) in [18, 12, 6, 0].into_iter().enumerate() {
            if i <= chunk.len() {
                out.push(ALPHABET[((n >> shift) & 63) as usize] as char);
            } else {
                out.push('=');
            }
        }
    }
    out
}

/// Asks the caster for `mount` (NTRIP 2 request, which NTRIP 1 casters also answer) and
/// returns the stream of RTCM bytes after the response header.
fn ntrip(
    host: &str,
    port: u16,
    mount: &str,
    credentials: Option<&str>,
    read_timeout: Duration,
) -> anyhow::Result<Box<dyn Read + Send>> {
    let mut stream = connect(host, port, read_timeout)?;
    let mut request = format!(
        "GET /{mount} HTTP/1.1\r\nHost: {host}:{port}\r\nNtrip-Version: Ntrip/2.0\r\nUser-Agent: \
         NTRIP pvt-app/{}\r\nConnection: close\r\n",
        env!("CARGO_PKG_VERSION")
    );
    if let Some(c) = credentials {
        request.push_str(&format!(
            "Authorization: Basic {}\r\n",
            base64(c.as_bytes())
        ));
    }
    request.push_str("\r\n");
    stream
        .write_all(request.as_bytes())
        .with_context(|| format!("ntrip://{host}:{port}/{mount}: sending the request"))?;
    let mut reader = BufReader::new(stream);
    let mut status = String::new();
    reader
        .read_line(&mut status)
        .with_context(|| format!("ntrip://{host}:{port}/{mount}: reading the response"))?;
    let status = status.trim_end().to_string();
    let ok =
        status.starts_with("ICY 200") || (status.starts_with("HTTP/1.") && status.contains(" 200"));
    let mut chunked = false;
    let mut sourcetable = false;
    if !status.starts_with("ICY") {
        loop {
            let mut line = String::new();
            if reader.read_line(&mut line)? == 0 {
                break;
            }
            let l = line.trim_end();
            if l.is_empty() {
                break;
            }
            let lower = l.to_ascii_lowercase();
            if lower.starts_with("transfer-encoding:") && lower.contains("chunked") {
                chunked = true;
            }
            if lower.starts_with("content-type:") && lower.contains("gnss/sourcetable") {
                sourcetable = true;
            }
        }
    }
    if status.starts_with("SOURCETABLE") || sourcetable {
        return Err(Refused(format!(
            "ntrip://{host}:{port}/{mount}: the caster has no such mount point (it sent its \
             source table)"
        ))
        .into());
    }
    if status.contains(" 401") {
        return Err(Refused(format!(
            "ntrip://{host}:{port}/{mount}: not authorised ({status}): check USER:PASS"
        ))
        .into());
    }
    if !ok {
        bail!("ntrip://{host}:{port}/{mount}: the caster answered {status:?}");
    }
    if chunked {
        Ok(Box::new(Chunked::new(reader)))
    } else {
        Ok(Box::new(reader))
    }
}

/// HTTP/1.1 chunked transfer decoding.
pub struct Chunked<R: BufRead> {
    inner: R,
    left: usize,
    done: bool,
}

impl<R: BufRead> Chunked<R> {
    /// Decodes the chunked body of `inner`.
    pub fn new(inner: R) -> Chunked<R> {
        Chunked {
            inner,
            left: 0,
            done: false,
        }
    }
}

impl<R: BufRead> Read for Chunked<R> {
    fn read(&mut self, buf: &mut [u8]) -> std::io::Result<usize> {
        while self.left == 0 {
            if self.done {
                return Ok(0);
            }
            let mut line = String::new();
            if self.inner.read_line(&mut line)? == 0 {
                return Ok(0);
            }
            let l = line.trim();
            if l.is_empty() {
                continue; // the CRLF after a chunk
            }
            let size = l.split(';').next().unwrap_or("");
            self.left = usize::from_str_radix(size.trim(), 16).map_err(|_| {
                std::io::Error::new(
                    std::io::ErrorKind::InvalidData,
                    format!("bad chunk size line {l:?}"),
                )
            })?;
            if self.left == 0 {
                self.done = true;
                return Ok(0);
            }
        }
        let n = buf.len().min(self.left);
        let got = self.inner.read(&mut buf[..n])?;
        if got == 0 {
            return Ok(0);
        }
        self.left -= got;
        Ok(got)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn base64_rfc4648_vectors() {
        // RFC 4648 §10.
        for (i, o) in [
            ("", ""),
            ("f", "Zg=="),
            ("fo", "Zm8="),
            ("foo", "Zm9v"),
            ("foob", "Zm9vYg=="),
            ("fooba", "Zm9vYmE="),
            ("foobar", "Zm9vYmFy"),
        ] {
            assert_eq!(base64(i.as_bytes()), o);
        }
    }

    #[test]
    fn chunked_bodies() {
        let body = b"4\r\nWiki\r\n5;ext=1\r\npedia\r\n0\r\n\r\n";
        let mut out = String::new();
        Chunked::new(&body[..])
            .read_to_string(&mut out)
            .expect("decodes");
        assert_eq!(out, "Wikipedia");
        let bad = b"zz\r\nWiki";
        assert!(Chunked::new(&bad[..]).read_to_string(&mut out).is_err());
    }

    #[test]
    fn sources() {
        assert_eq!(Source::parse("-").ok(), Some(Source::Stdin));
        assert_eq!(
            Source::parse("tcp://localhost:2101").ok(),
            Some(Source::Tcp {
                host: "localhost".into(),
                port: 2101
            })
        );
        assert_eq!(
            Source::parse("ntrip://u:p@caster.example:2101/MOUNT1").ok(),
            Some(Source::Ntrip {
                host: "caster.example".into(),
                port: 2101,
                mount: "MOUNT1".into(),
                credentials: Some("u:p".into())
            })
        );
        for bad in [
            "tcp://host",
            "tcp://host:0",
            "ntrip://host:2101",
            "ftp://x:1",
            "/no/such/file",
        ] {
            let e = Source::parse(bad).expect_err(bad).to_string();
            assert!(e.contains("valid:"), "{e}");
        }
    }
}
