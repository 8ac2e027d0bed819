//! Station messages: 1005/1006 (antenna reference point), 1007/1008/1033 (antenna and receiver
//! descriptors), 1013 (system parameters: the date).

use crate::bits::Bits;
use crate::MessageError;

/// Antenna reference point of a station (1005, 1006).
#[derive(Debug, Clone, PartialEq)]
pub struct StationPosition {
    /// Reference station id.
    pub station_id: u16,
    /// ITRF realisation year field (DF021), as sent.
    pub itrf_year: u8,
    /// Antenna reference point, ECEF (m), in the frame the station uses (not necessarily
    /// ITRF: the STR2 streams send GDA94).
    pub arp_ecef_m: [f64; 3],
    /// Antenna height above the marker (m), 1006 only.
    pub antenna_height_m: Option<f64>,
}

/// Antenna and receiver descriptors (1007, 1008, 1033); empty strings where not sent.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct StationEquipment {
    /// Reference station id.
    pub station_id: u16,
    /// Antenna descriptor (IGS name).
    pub antenna_type: String,
    /// Antenna setup id.
    pub antenna_setup_id: u8,
    /// Antenna serial number (1008, 1033).
    pub antenna_serial: String,
    /// Receiver type (1033).
    pub receiver_type: String,
    /// Receiver firmware version (1033).
    pub receiver_firmware: String,
    /// Receiver serial number (1033).
    pub receiver_serial: String,
}

/// The date of message 1013: modified Julian day, seconds of the UTC day, leap seconds.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct SystemDate {
    /// Reference station id.
    pub station_id: u16,
    /// Modified Julian day number (UTC).
    pub mjd: u32,
    /// Seconds of the UTC day.
    pub seconds_of_day: u32,
    /// GPS - UTC leap seconds.
    pub leap_seconds: u8,
}

/// Decodes 1005 or 1006.
pub fn decode_station_position(payload: &[u8]) -> Result<StationPosition, MessageError> {
    let mut b = Bits::new(payload);
    let t = b.u(12)? as u16;
    let station_id = b.u(12)? as u16;
    let itrf_year = b.u(6)? as u8;
    b.skip(4)?; // GPS, GLONASS, Galileo, reference-station indicators
    let x = b.s(38)? as f64 * 1e-4;
    b.skip(2)?; // single receiver oscillator, reserved
    let y = b.s(38)? as f64 * 1e-4;
    b.skip(2)?; // quarter-cycle indicator
    let z = b.s(38)? as f64 * 1e-4;
    let antenna_height_m = if t == 1006 {
        Some(b.u(16)? as f64 * 1e-4)
    } else {
        None
    };
    Ok(StationPosition {
        station_id,
        itrf_year,
        arp_ecef_m: [x, y, z],
        antenna_height_m,
    })
}

fn counted_text(b: &mut Bits<'_>) -> Result<String, MessageError> {
    let n = b.u(8)? as usize;
    if n > 31 {
        return Err(MessageError::Invalid(format!(
            "descriptor of {n} characters"
        )));
    }
    b.text(n)
}

/// Decodes 1007, 1008 or 1033.
pub fn decode_equipment(payload: &[u8]) -> Result<StationEquipment, MessageError> {
    let mut b = Bits::new(payload);
    let t = b.u(12)? as u16;
    let mut e = StationEquipment {
        station_id: b.u(12)? as u16,
        ..StationEquipment::default()
    };
    e.antenna_type = counted_text(&mut b)?;
    e.antenna_setup_id = b.u(8)? as u8;
    if t == 1008 || t == 1033 {
        e.antenna_serial = counted_text(&mut b)?;
    }
    if t == 1033 {
        e.receiver_type = counted_text(&mut b)?;
        e.receiver_firmware = counted_text(&mut b)?;
        e.receiver_serial = counted_text(&mut b)?;
    }
    Ok(e)
}

/// Decodes the date of 1013 (the announcement list after it is not needed).
pub fn decode_system_date(payload: &[u8]) -> Result<SystemDate, MessageError> {
    let mut b = Bits::new(payload);
    b.skip(12)?;
    Ok(SystemDate {
        station_id: b.u(12)? as u16,
        mjd: b.u32(16)?,
        seconds_of_day: b.u32(17)?,
        leap_seconds: {
            b.skip(5)?; // number of announced messages
            b.u(8)? as u8
        },
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_standard_example_1005() {
        // RTCM 10403.3 example: station 2003 at X 1114104.5999, Y -4850729.7108,
        // Z 3975521.4643 m (the published decode, as pyrtcm and RTKLIB reproduce it).
        let payload = [
            0x3E, 0xD7, 0xD3, 0x02, 0x02, 0x98, 0x0E, 0xDE, 0xEF, 0x34, 0xB4, 0xBD, 0x62, 0xAC,
            0x09, 0x41, 0x98, 0x6F, 0x33,
        ];
        let p = decode_station_position(&payload).expect("a 1005");
        assert_eq!(p.station_id, 2003);
        let want = [1_114_104.5999, -4_850_729.7108, 3_975_521.4643];
        for (g, w) in p.arp_ecef_m.iter().zip(want) {
            assert!((g - w).abs() < 1e-6, "{g} vs {w}");
        }
        assert!(decode_station_position(&payload[..10]).is_err());
    }
}
