//! The records of one block of a scanned file ([`super::scan::Block`]), streamed.
//!
//! Chunks are decoded by the mcap crate's own sans-I/O [`LinearReader`]: its zstd/lz4
//! decompressors, its chunk-CRC check (`validate_chunk_crcs`) and its record-length limit
//! (`record_length_limit`, which also keeps its `9 + len` arithmetic from overflowing — the
//! source of the crate's "attempted to read past end of buffer" panic on a maximal length).
//! It is fed a chunk record rebuilt from the sizes the scan settled on (so a size field that
//! the scan found wrong does not mislead it) followed by exactly the chunk's compressed bytes
//! from the file, never more: a record inside the chunk cannot reach past it.

use std::io::{Cursor, Read};

use mcap::sans_io::{LinearReadEvent, LinearReader, LinearReaderOptions};

use super::scan::{ChunkLoc, ChunkSizes, FileBytes};

/// Largest piece handed to the reader per read request (bytes).
const FEED_BYTES: usize = 1 << 20;

/// A chunk record header (opcode, length, header fields) carrying `sizes`.
fn chunk_record_header(loc: &ChunkLoc, sizes: &ChunkSizes) -> Vec<u8> {
    let c = sizes.compression.as_bytes();
    let header_len = 8 + 8 + 8 + 4 + 4 + c.len() as u64 + 8;
    let mut h = Vec::with_capacity(9 + header_len as usize);
    h.push(mcap::records::op::CHUNK);
    h.extend(
        header_len
            .saturating_add(sizes.compressed_size)
            .to_le_bytes(),
    );
    h.extend(loc.log_time.0.to_le_bytes());
    h.extend(loc.log_time.1.to_le_bytes());
    h.extend(sizes.uncompressed_size.to_le_bytes());
    h.extend(loc.crc.to_le_bytes());
    h.extend((c.len() as u32).to_le_bytes());
    h.extend(c);
    h.extend(sizes.compressed_size.to_le_bytes());
    h
}

/// Calls `f(opcode, body)` for each record of the chunk at `loc` decoded with `sizes`.
/// `Ok` only if the whole chunk decoded and, with `check_crc` and a recorded CRC, the CRC
/// matched; on `Err`, `f` has seen the records before the failure. Records inside the chunk
/// are limited to `min(limit, uncompressed size)` bytes (at least 4 KiB).
pub(crate) fn chunk_records(
    fb: &mut FileBytes,
    loc: &ChunkLoc,
    sizes: &ChunkSizes,
    check_crc: bool,
    limit: u64,
    f: &mut dyn FnMut(u8, &[u8]) -> Result<(), String>,
) -> Result<(), String> {
    let head = chunk_record_header(loc, sizes);
    let file = fb.file_at(loc.data_offset).map_err(|e| e.to_string())?;
    let mut src = Cursor::new(head).chain(file.take(sizes.compressed_size));
    let inner_limit = limit.min(sizes.uncompressed_size.max(4096));
    let opts = LinearReaderOptions::default()
        .with_skip_start_magic(true)
        .with_skip_end_magic(true)
        .with_validate_chunk_crcs(check_crc)
        .with_record_length_limit(usize::try_from(inner_limit).unwrap_or(usize::MAX));
    let mut lr = LinearReader::new_with_options(opts);
    while let Some(ev) = lr.next_event() {
        match ev {
            Ok(LinearReadEvent::ReadRequest(n)) => {
                let n = n.clamp(1, FEED_BYTES);
                let got = src.read(lr.insert(n)).map_err(|e| e.to_string())?;
                lr.notify_read(got);
            }
            Ok(LinearReadEvent::Record { opcode, data }) => f(opcode, data)?,
            Err(e) => return Err(e.to_string()),
        }
    }
    Ok(())
}

/// Calls `f(opcode, body)` for each record in `[offset, offset + length)`, records outside
/// chunks whose framing the scan checked.
pub(crate) fn plain_records(
    fb: &mut FileBytes,
    offset: u64,
    length: u64,
    f: &mut dyn FnMut(u8, &[u8]) -> Result<(), String>,
) -> Result<(), String> {
    let bytes = fb.read_vec(offset, length).map_err(|e| e.to_string())?;
    let mut at = 0usize;
    while at < bytes.len() {
        if bytes.len() - at < 9 {
            return Err("records end inside a record header".into());
        }
        let opcode = bytes[at];
        let len = u64::from_le_bytes(bytes[at + 1..at + 9].try_into().expect("8 bytes"));
        let room = (bytes.len() - at - 9) as u64;
        if len > room {
            return Err(format!("record claims {len} bytes, {room} remain"));
        }
        let body = &bytes[at + 9..at + 9 + len as usize];
        f(opcode, body)?;
        at += 9 + len as usize;
    }
    Ok(())
}
