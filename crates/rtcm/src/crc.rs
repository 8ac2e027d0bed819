//! CRC-24Q (Qualcomm), the checksum of RTCM 3 frames: polynomial 0x1864CFB, initial value 0,
//! over the preamble, the length field and the payload (RTCM 10403.3 §4.2).

/// The polynomial, bit 24 included.
const POLY: u32 = 0x0186_4CFB;

/// One entry per byte value, computed at compile time.
const TABLE: [u32; 256] = table();

const fn table() -> [u32; 256] {
    let mut t = [0u32; 256];
    let mut i = 0;
    while i < 256 {
        let mut crc = (i as u32) << 16;
        let mut bit = 0;
        while bit < 8 {
            crc <<= 1;
            if crc & 0x0100_0000 != 0 {
                crc ^= POLY;
            }
            bit += 1;
        }
        t[i] = crc & 0x00FF_FFFF;
        i += 1;
    }
    t
}

/// The CRC-24Q of `bytes` (24 bits in a `u32`).
pub fn crc24q(bytes: &[u8]) -> u32 {
    bytes.iter().fold(0u32, |crc, &b| {
        ((crc << 8) & 0x00FF_FFFF) ^ TABLE[(((crc >> 16) as u8) ^ b) as usize]
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Bit-by-bit reference of the same polynomial (the definition, not the table).
    fn bitwise(bytes: &[u8]) -> u32 {
        let mut crc: u32 = 0;
        for &b in bytes {
            crc ^= u32::from(b) << 16;
            for _ in 0..8 {
                crc <<= 1;
                if crc & 0x0100_0000 != 0 {
                    crc ^= POLY;
                }
            }
        }
        crc & 0x00FF_FFFF
    }

    #[test]
    fn table_matches_the_bitwise_definition() {
        let data: Vec<u8> = (0..=255u8).chain([0xD3, 0x00, 0x13, 0x3E]).collect();
        for n in [0, 1, 3, 17, data.len()] {
            assert_eq!(crc24q(&data[..n]), bitwise(&data[..n]));
        }
    }

    #[test]
    fn known_frame_checks() {
        // The example message 1005 of RTCM 10403.3 (station 2003), whose frame ends with the
        // CRC bytes 36 0B 98 (also checked by an independent bitwise Python implementation).
        let frame = [
            0xD3, 0x00, 0x13, 0x3E, 0xD7, 0xD3, 0x02, 0x02, 0x98, 0x0E, 0xDE, 0xEF, 0x34, 0xB4,
            0xBD, 0x62, 0xAC, 0x09, 0x41, 0x98, 0x6F, 0x33,
        ];
        assert_eq!(crc24q(&frame), 0x36_0B_98);
    }
}
