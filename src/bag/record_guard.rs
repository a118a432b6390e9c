//! Record parsing that cannot be made to allocate by a hostile length prefix.
//!
//! `mcap::parse_record` (mcap 0.26) reads every string field with binrw, which reserves the
//! string's claimed length (up to 4 GiB) before it finds out the record is shorter; an
//! attachment record shorter than its fixed fields makes it slice out of range (a panic). This
//! module is the upstream-style fix as a wrapper: [`parse`] walks the length prefixes of the
//! record layout (MCAP spec, "Records") and refuses the record unless each one fits in the
//! bytes that remain, and only then hands the body to `mcap::parse_record`.

use mcap::records::{Record, op};

/// A field of a record layout.
#[derive(Clone, Copy)]
enum Field {
    /// Fixed-size bytes.
    Fixed(usize),
    /// `uint32` length + that many bytes (string, schema data).
    Str,
    /// `uint32` byte length + `string → string` pairs filling it exactly.
    StrMap,
    /// `uint32` byte length + entries of this size filling it exactly.
    Array(usize),
    /// `uint64` length + that many bytes + a 4-byte CRC (attachment data).
    Bytes64Crc,
}

use Field::*;

/// Field layout of the records whose bodies `mcap::parse_record` parses.
fn layout(opcode: u8) -> Option<&'static [Field]> {
    Some(match opcode {
        op::HEADER => &[Str, Str],
        op::FOOTER => &[Fixed(20)],
        op::SCHEMA => &[Fixed(2), Str, Str, Str],
        op::CHANNEL => &[Fixed(4), Str, Str, StrMap],
        op::MESSAGE => &[Fixed(22)],
        // The chunk's records field is not parsed here: [`super::chunk`] streams it.
        op::CHUNK => &[Fixed(28), Str, Fixed(8)],
        op::MESSAGE_INDEX => &[Fixed(2), Array(16)],
        op::CHUNK_INDEX => &[Fixed(32), Array(10), Fixed(8), Str, Fixed(16)],
        op::ATTACHMENT => &[Fixed(16), Str, Str, Bytes64Crc],
        op::ATTACHMENT_INDEX => &[Fixed(40), Str, Str],
        op::STATISTICS => &[Fixed(42), Array(10)],
        op::METADATA => &[Str, StrMap],
        op::METADATA_INDEX => &[Fixed(16), Str],
        op::SUMMARY_OFFSET => &[Fixed(17)],
        op::DATA_END => &[Fixed(4)],
        _ => return None,
    })
}

fn u32_at(b: &[u8], at: usize) -> Option<usize> {
    let v = u32::from_le_bytes(b.get(at..at + 4)?.try_into().ok()?);
    usize::try_from(v).ok()
}

fn u64_at(b: &[u8], at: usize) -> Option<u64> {
    Some(u64::from_le_bytes(b.get(at..at + 8)?.try_into().ok()?))
}

/// Length of a `uint32`-prefixed field at `at` (prefix included), if it fits in `end`.
fn prefixed(b: &[u8], at: usize, end: usize) -> Result<usize, String> {
    let n = u32_at(b, at).filter(|_| at + 4 <= end).ok_or_else(|| {
        format!("length prefix at byte {at} runs past the end of the record ({end} bytes)")
    })?;
    if n > end - at - 4 {
        return Err(format!(
            "field at byte {at} claims {n} bytes, only {} remain in the record",
            end - at - 4
        ));
    }
    Ok(4 + n)
}

/// Checks that every length prefix of `body` (a record with `opcode`) fits inside it.
pub(crate) fn check(opcode: u8, body: &[u8]) -> Result<(), String> {
    let Some(fields) = layout(opcode) else {
        return Ok(());
    };
    let end = body.len();
    let mut at = 0usize;
    for f in fields {
        at += match *f {
            Fixed(n) => {
                if n > end - at {
                    return Err(format!(
                        "record of {end} bytes is too short for its fixed fields"
                    ));
                }
                n
            }
            Str => prefixed(body, at, end)?,
            Array(size) => {
                let n = prefixed(body, at, end)?;
                if !(n - 4).is_multiple_of(size) {
                    return Err(format!(
                        "array at byte {at} of {} bytes is not a whole number of {size}-byte entries",
                        n - 4
                    ));
                }
                n
            }
            StrMap => {
                let n = prefixed(body, at, end)?;
                let map_end = at + n;
                let mut p = at + 4;
                while p < map_end {
                    p += prefixed(body, p, map_end)?;
                    p += prefixed(body, p, map_end)?;
                }
                n
            }
            Bytes64Crc => {
                let n = u64_at(body, at).ok_or("attachment data length missing")?;
                let room = (end - at).saturating_sub(8 + 4) as u64;
                if end - at < 12 || n > room {
                    return Err(format!(
                        "attachment claims {n} data bytes, only {room} remain in the record"
                    ));
                }
                8 + n as usize + 4
            }
        };
    }
    Ok(())
}

/// [`check`], then `mcap::parse_record`.
pub(crate) fn parse(opcode: u8, body: &[u8]) -> Result<Record<'_>, String> {
    check(opcode, body)?;
    mcap::parse_record(opcode, body).map_err(|e| e.to_string())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn s(x: &str) -> Vec<u8> {
        let mut v = (x.len() as u32).to_le_bytes().to_vec();
        v.extend_from_slice(x.as_bytes());
        v
    }

    #[test]
    fn accepts_well_formed_and_refuses_overlong_prefixes() {
        let mut ch = vec![1, 0, 2, 0];
        ch.extend(s("/t"));
        ch.extend(s("cdr"));
        let mut map = s("k");
        map.extend(s("v"));
        ch.extend((map.len() as u32).to_le_bytes());
        ch.extend(&map);
        assert!(matches!(parse(op::CHANNEL, &ch), Ok(Record::Channel(_))));
        // The topic string claims 4 GiB − 1: refused before binrw reserves it.
        let mut bad = ch.clone();
        bad[4..8].copy_from_slice(&u32::MAX.to_le_bytes());
        assert!(parse(op::CHANNEL, &bad).unwrap_err().contains("claims"));
        // A map entry that runs past the map.
        let mut bad = ch.clone();
        let key_len_at = ch.len() - map.len();
        bad[key_len_at..key_len_at + 4].copy_from_slice(&100u32.to_le_bytes());
        assert!(parse(op::CHANNEL, &bad).is_err());
        // Cut anywhere: never a panic, always an error.
        for n in 0..ch.len() {
            assert!(parse(op::CHANNEL, &ch[..n]).is_err(), "cut at {n}");
        }
    }

    #[test]
    fn short_attachment_is_an_error_not_a_panic() {
        let mut a = vec![0u8; 16];
        a.extend(s("n"));
        a.extend(s("m"));
        a.extend(5u64.to_le_bytes());
        a.extend(b"hello");
        a.extend(0u32.to_le_bytes());
        assert!(matches!(
            parse(op::ATTACHMENT, &a),
            Ok(Record::Attachment { .. })
        ));
        for n in 0..a.len() {
            assert!(parse(op::ATTACHMENT, &a[..n]).is_err(), "cut at {n}");
        }
    }
}
