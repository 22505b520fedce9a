//! Servers that misbehave below HTTP's level of politeness, on plain `std::net` threads:
//! they never answer, trickle their body, or close the connection mid-body. Each connection
//! gets its own thread, which ends when the client goes away.
#![allow(dead_code)] // each test binary uses a different subset

use std::io::{Read, Write};
use std::net::{TcpListener, TcpStream};
use std::sync::Arc;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::Duration;

/// What a raw server does with each connection.
#[derive(Clone, Copy, Debug)]
pub enum Misbehaviour {
    /// Reads the request, then says nothing until the client hangs up.
    NeverAnswers,
    /// Sends 200 headers for a 1,000-byte body, then one body byte per second.
    Trickles,
    /// Sends 200 headers for a 1,000-byte body, 100 bytes of it, then closes.
    ClosesMidBody,
}

/// A running raw server.
pub struct RawServer {
    /// Base URL including `/v1`.
    pub url: String,
    connections: Arc<AtomicUsize>,
}

impl RawServer {
    /// Listens on a loopback port and treats every connection as `how`.
    pub fn start(how: Misbehaviour) -> RawServer {
        let listener = TcpListener::bind("127.0.0.1:0").unwrap();
        let url = format!("http://{}/v1", listener.local_addr().unwrap());
        let connections = Arc::new(AtomicUsize::new(0));
        let counter = Arc::clone(&connections);
        std::thread::spawn(move || {
            for stream in listener.incoming() {
                let Ok(stream) = stream else { return };
                counter.fetch_add(1, Ordering::SeqCst);
                std::thread::spawn(move || serve(stream, how));
            }
        });
        RawServer { url, connections }
    }

    /// Connections accepted so far (one per HTTP attempt: the client does not reuse a
    /// connection that failed).
    pub fn connections(&self) -> usize {
        self.connections.load(Ordering::SeqCst)
    }
}

/// Reads one request's headers and its `Content-Length` body; `false` if the client left.
fn read_request(stream: &mut TcpStream) -> bool {
    let mut buf = Vec::new();
    let mut chunk = [0u8; 4096];
    let header_end = loop {
        match stream.read(&mut chunk) {
            Ok(0) | Err(_) => return false,
            Ok(n) => buf.extend_from_slice(&chunk[..n]),
        }
        if let Some(i) = buf.windows(4).position(|w| w == b"\r\n\r\n") {
            break i + 4;
        }
    };
    let head = String::from_utf8_lossy(&buf[..header_end]).to_ascii_lowercase();
    let length: usize = head
        .lines()
        .find_map(|l| l.strip_prefix("content-length:"))
        .and_then(|v| v.trim().parse().ok())
        .unwrap_or(0);
    while buf.len() < header_end + length {
        match stream.read(&mut chunk) {
            Ok(0) | Err(_) => return false,
            Ok(n) => buf.extend_from_slice(&chunk[..n]),
        }
    }
    true
}

const HEADERS: &[u8] =
    b"HTTP/1.1 200 OK\r\ncontent-type: application/json\r\ncontent-length: 1000\r\n\r\n";

fn serve(mut stream: TcpStream, how: Misbehaviour) {
    if !read_request(&mut stream) {
        return;
    }
    match how {
        Misbehaviour::NeverAnswers => {
            // Wait for the client to hang up (read returns 0 or fails).
            let mut sink = [0u8; 256];
            while matches!(stream.read(&mut sink), Ok(n) if n > 0) {}
        }
        Misbehaviour::Trickles => {
            if stream.write_all(HEADERS).is_err() {
                return;
            }
            let body = br#"{"choices":[{"message":{"content":"#;
            for byte in body.iter().cycle().take(1000) {
                if stream
                    .write_all(&[*byte])
                    .and_then(|()| stream.flush())
                    .is_err()
                {
                    return;
                }
                std::thread::sleep(Duration::from_secs(1));
            }
        }
        Misbehaviour::ClosesMidBody => {
            let _ = stream.write_all(HEADERS);
            let _ = stream.write_all(&[b' '; 100]);
            let _ = stream.flush();
            let _ = stream.shutdown(std::net::Shutdown::Both);
        }
    }
}
