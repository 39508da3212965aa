//! A deterministic zip archive of stored (uncompressed) files, the container an FMU is (FMI 2.0
//! §2.3 allows "store"): local headers, central directory, end record (PKWARE APPNOTE 4.3), a
//! fixed 1980-01-01 timestamp so that the same files give the same bytes.

/// CRC-32 (IEEE 802.3, reflected polynomial 0xEDB88320) as zip stores it.
pub fn crc32(data: &[u8]) -> u32 {
    let table: [u32; 256] = std::array::from_fn(|n| {
        (0..8).fold(n as u32, |c, _| {
            if c & 1 == 1 {
                0xEDB8_8320 ^ (c >> 1)
            } else {
                c >> 1
            }
        })
    });
    !data.iter().fold(!0u32, |c, &b| {
        table[((c ^ u32::from(b)) & 0xFF) as usize] ^ (c >> 8)
    })
}

/// An archive's file names and contents, in order; `None` when a size or count exceeds what a
/// zip without the zip64 extension holds (4 GiB, 65 535 files).
pub fn stored_zip(files: &[(&str, &[u8])]) -> Option<Vec<u8>> {
    const VERSION: u16 = 20;
    const UTF8_NAMES: u16 = 1 << 11;
    const DOS_DATE_1980_01_01: u16 = (1 << 5) | 1;
    let mut out = Vec::new();
    let mut central = Vec::new();
    for (name, data) in files {
        let offset = u32::try_from(out.len()).ok()?;
        let size = u32::try_from(data.len()).ok()?;
        let name_len = u16::try_from(name.len()).ok()?;
        let crc = crc32(data);
        // Local file header.
        out.extend(0x0403_4b50u32.to_le_bytes());
        for v in [VERSION, UTF8_NAMES, 0, 0, DOS_DATE_1980_01_01] {
            out.extend(v.to_le_bytes());
        }
        for v in [crc, size, size] {
            out.extend(v.to_le_bytes());
        }
        out.extend(name_len.to_le_bytes());
        out.extend(0u16.to_le_bytes());
        out.extend(name.as_bytes());
        out.extend_from_slice(data);
        // Its central directory entry: made by Unix (3), a regular file rw-r--r--.
        central.extend(0x0201_4b50u32.to_le_bytes());
        for v in [
            (3 << 8) | VERSION,
            VERSION,
            UTF8_NAMES,
            0,
            0,
            DOS_DATE_1980_01_01,
        ] {
            central.extend(v.to_le_bytes());
        }
        for v in [crc, size, size] {
            central.extend(v.to_le_bytes());
        }
        for v in [name_len, 0, 0, 0, 0] {
            central.extend(v.to_le_bytes());
        }
        central.extend((0o100_644u32 << 16).to_le_bytes());
        central.extend(offset.to_le_bytes());
        central.extend(name.as_bytes());
    }
    let count = u16::try_from(files.len()).ok()?;
    let central_offset = u32::try_from(out.len()).ok()?;
    let central_size = u32::try_from(central.len()).ok()?;
    out.extend(central);
    // End of central directory record.
    out.extend(0x0605_4b50u32.to_le_bytes());
    for v in [0, 0, count, count] {
        out.extend(v.to_le_bytes());
    }
    out.extend(central_size.to_le_bytes());
    out.extend(central_offset.to_le_bytes());
    out.extend(0u16.to_le_bytes());
    Some(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn crc32_matches_the_check_value() {
        // The catalogued check value of CRC-32/ISO-HDLC.
        assert_eq!(crc32(b"123456789"), 0xCBF4_3926);
        assert_eq!(crc32(b""), 0);
    }

    #[test]
    fn the_archive_is_laid_out_as_appnote_says() {
        let zip = stored_zip(&[("a.txt", b"hello"), ("d/b", b"")]).unwrap();
        // Two local headers (30 bytes + name + data), two central entries (46 + name), the
        // end record (22 bytes).
        let locals = (30 + 5 + 5) + (30 + 3);
        let centrals = (46 + 5) + (46 + 3);
        assert_eq!(zip.len(), locals + centrals + 22);
        assert_eq!(&zip[30..35], b"a.txt");
        assert_eq!(&zip[35..40], b"hello");
        assert_eq!(&zip[14..18], &crc32(b"hello").to_le_bytes());
        let end = &zip[zip.len() - 22..];
        assert_eq!(&end[..4], &0x0605_4b50u32.to_le_bytes());
        assert_eq!(&end[10..12], &2u16.to_le_bytes());
        assert_eq!(&end[12..16], &(centrals as u32).to_le_bytes());
        assert_eq!(&end[16..20], &(locals as u32).to_le_bytes());
        // Deterministic.
        assert_eq!(
            zip,
            stored_zip(&[("a.txt", b"hello"), ("d/b", b"")]).unwrap()
        );
    }
}
