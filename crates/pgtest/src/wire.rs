//! Just enough of the PostgreSQL frontend/backend protocol 3.0 (PostgreSQL documentation,
//! "Frontend/Backend Protocol", "Message Formats") to check that a server accepts connections
//! and to run simple statements: the startup message with trust authentication, the simple
//! query protocol, and Terminate. Every value comes back as text (or `None` for NULL).

use std::io::{Read, Write};
use std::net::TcpStream;
use std::time::Duration;

use crate::error::{failed, PgError};

/// Protocol version 3.0.
const PROTOCOL_3_0: i32 = 196_608;

/// A row of a result, each column as text.
pub type Row = Vec<Option<String>>;

/// Connects to `database` on `127.0.0.1:port` as `user` (trust authentication), runs `sql`
/// with the simple query protocol and returns the rows of its last statement.
pub fn simple_query(port: u16, user: &str, database: &str, sql: &str) -> Result<Vec<Row>, PgError> {
    let mut stream = TcpStream::connect(("127.0.0.1", port))
        .map_err(|e| failed(&format!("connecting to 127.0.0.1:{port}"), e))?;
    let timeout = Some(Duration::from_secs(60));
    stream
        .set_read_timeout(timeout)
        .and_then(|()| stream.set_write_timeout(timeout))
        .map_err(|e| failed("setting socket timeouts", e))?;
    let mut body = PROTOCOL_3_0.to_be_bytes().to_vec();
    for (key, value) in [("user", user), ("database", database)] {
        body.extend(key.as_bytes());
        body.push(0);
        body.extend(value.as_bytes());
        body.push(0);
    }
    body.push(0);
    send(&mut stream, None, &body)?;
    read_until_ready(&mut stream)?;
    let mut query = sql.as_bytes().to_vec();
    query.push(0);
    send(&mut stream, Some(b'Q'), &query)?;
    let rows = read_until_ready(&mut stream);
    // Terminate; the server closes the connection, whatever happened to the query.
    let _ = send(&mut stream, Some(b'X'), &[]);
    rows
}

fn send(stream: &mut TcpStream, tag: Option<u8>, body: &[u8]) -> Result<(), PgError> {
    let mut message = Vec::with_capacity(body.len() + 5);
    message.extend(tag);
    message.extend(((body.len() + 4) as i32).to_be_bytes());
    message.extend(body);
    stream
        .write_all(&message)
        .map_err(|e| failed("writing to the server", e))
}

/// Reads messages up to ReadyForQuery; returns the data rows seen, or the first error the
/// server reported (after reading on to ReadyForQuery, or to the end of the connection when
/// the server closes it, as it does after an error during startup).
fn read_until_ready(stream: &mut TcpStream) -> Result<Vec<Row>, PgError> {
    let mut rows = Vec::new();
    let mut error = None;
    loop {
        let mut header = [0u8; 5];
        if let Err(e) = stream.read_exact(&mut header) {
            return Err(error.unwrap_or_else(|| failed("reading from the server", e)));
        }
        let len = i32::from_be_bytes([header[1], header[2], header[3], header[4]]);
        let mut body = vec![0u8; (len.max(4) - 4) as usize];
        stream
            .read_exact(&mut body)
            .map_err(|e| failed("reading from the server", e))?;
        match header[0] {
            b'R' => {
                let code = i32::from_be_bytes(word(&body, 0)?);
                if code != 0 {
                    return Err(PgError::Failed(format!(
                        "the server asks for authentication (request {code}); the throwaway server trusts every local connection"
                    )));
                }
            }
            b'E' => error = Some(server_error(&body)),
            b'D' => rows.push(data_row(&body)?),
            b'Z' => return error.map_or(Ok(rows), Err),
            // ParameterStatus, BackendKeyData, NoticeResponse, RowDescription,
            // CommandComplete, EmptyQueryResponse: nothing to keep.
            _ => {}
        }
    }
}

fn word(body: &[u8], at: usize) -> Result<[u8; 4], PgError> {
    body.get(at..at + 4)
        .and_then(|b| b.try_into().ok())
        .ok_or_else(|| PgError::Failed("a truncated message from the server".into()))
}

/// ErrorResponse: fields of a type byte and a NUL-terminated string, up to a NUL byte.
fn server_error(body: &[u8]) -> PgError {
    let (mut code, mut message) = (String::new(), String::new());
    for field in body.split(|&b| b == 0).filter(|f| !f.is_empty()) {
        let text = String::from_utf8_lossy(&field[1..]).into_owned();
        match field[0] {
            b'C' => code = text,
            b'M' => message = text,
            _ => {}
        }
    }
    PgError::Server { code, message }
}

/// DataRow: a column count, then each column's length (−1 for NULL) and bytes.
fn data_row(body: &[u8]) -> Result<Row, PgError> {
    let count = body
        .get(0..2)
        .map(|b| u16::from_be_bytes([b[0], b[1]]))
        .ok_or_else(|| PgError::Failed("a truncated data row".into()))?;
    let mut at = 2;
    (0..count)
        .map(|_| {
            let len = i32::from_be_bytes(word(body, at)?);
            at += 4;
            if len < 0 {
                return Ok(None);
            }
            let end = at + len as usize;
            let value = body
                .get(at..end)
                .ok_or_else(|| PgError::Failed("a truncated data row".into()))?;
            at = end;
            Ok(Some(String::from_utf8_lossy(value).into_owned()))
        })
        .collect()
}
