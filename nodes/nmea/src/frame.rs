//! NMEA 0183 framing (IEC 61162-1 section 7; NMEA Revealed): `$TTSSS,f1,...*HH<CR><LF>`,
//! `!` for encapsulated (AIS) sentences, HH the XOR of every byte between
//! the start character and `*`, at most 82 characters with the CR LF.

use serde::Serialize;

/// Longest sentence, start character to LF included.
pub const MAX_LEN: usize = 82;

/// XOR of every byte of `body` (the text between `$`/`!` and `*`).
pub fn checksum(body: &str) -> u8 {
    body.bytes().fold(0, |a, b| a ^ b)
}

/// A framed sentence: `start` (`$` or `!`), `body`, checksum, CR LF.
/// Panics if it is longer than [`MAX_LEN`]: every encoder here sizes its
/// fields to fit (unit tests try the extremes).
pub fn frame(start: char, body: &str) -> String {
    let s = format!("{start}{body}*{:02X}\r\n", checksum(body));
    assert!(
        s.len() <= MAX_LEN,
        "sentence over {MAX_LEN} characters: {s}"
    );
    s
}

/// Why a line from a device was not applied: the keys of summary.json's
/// `nmea.rejected` counts (docs/hil.md, "Bad input").
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Reject {
    /// Longer than 82 characters.
    Overlong,
    /// Bytes outside printable ASCII.
    Binary,
    /// Not `$`/`!`...`*HH`.
    Garbage,
    /// The checksum does not match.
    Checksum,
    /// A well-framed sentence this bridge does not know.
    Unknown,
    /// A command field missing, not a number, or out of its range.
    OutOfRange,
    /// A valid command that cannot be applied (status invalid, magnetic
    /// reference, astern, a mode the simulator has not).
    Unapplicable,
    /// A command from a client that does not hold the helm.
    Refused,
    /// More lines than the flood limit in one second of wall time.
    Flood,
}

impl Reject {
    pub const ALL: [Reject; 9] = [
        Reject::Overlong,
        Reject::Binary,
        Reject::Garbage,
        Reject::Checksum,
        Reject::Unknown,
        Reject::OutOfRange,
        Reject::Unapplicable,
        Reject::Refused,
        Reject::Flood,
    ];
    pub fn name(self) -> &'static str {
        match self {
            Reject::Overlong => "overlong",
            Reject::Binary => "binary",
            Reject::Garbage => "garbage",
            Reject::Checksum => "checksum",
            Reject::Unknown => "unknown",
            Reject::OutOfRange => "out_of_range",
            Reject::Unapplicable => "unapplicable",
            Reject::Refused => "refused",
            Reject::Flood => "flood",
        }
    }
}

/// A well-framed sentence: talker, sentence formatter, fields.
#[derive(Debug, Clone, PartialEq)]
pub struct Parsed<'a> {
    pub talker: &'a str,
    pub kind: &'a str,
    pub fields: Vec<&'a str>,
}

impl Parsed<'_> {
    /// Field `i`, empty if absent.
    pub fn field(&self, i: usize) -> &str {
        self.fields.get(i).copied().unwrap_or("")
    }
}

/// Checks the framing of one line (without or with its CR LF).
pub fn parse(line: &[u8]) -> Result<Parsed<'_>, Reject> {
    let line = line.strip_suffix(b"\n").unwrap_or(line);
    let line = line.strip_suffix(b"\r").unwrap_or(line);
    if line.len() + 2 > MAX_LEN {
        return Err(Reject::Overlong);
    }
    if !line.iter().all(|b| (0x20..0x7f).contains(b)) {
        return Err(Reject::Binary);
    }
    let text = std::str::from_utf8(line).map_err(|_| Reject::Binary)?;
    let (start, rest) = text.split_at_checked(1).ok_or(Reject::Garbage)?;
    if start != "$" && start != "!" {
        return Err(Reject::Garbage);
    }
    let (body, hh) = rest.rsplit_once('*').ok_or(Reject::Garbage)?;
    let sum = match (hh.len(), u8::from_str_radix(hh, 16)) {
        (2, Ok(x)) => x,
        _ => return Err(Reject::Garbage),
    };
    if checksum(body) != sum {
        return Err(Reject::Checksum);
    }
    let mut parts = body.split(',');
    let addr = parts.next().unwrap_or("");
    // IEC 61162-1: the address field is upper-case letters and digits; a
    // lower-case one (`$gprmc`) is not a sentence at all.
    if addr.len() != 5
        || !addr
            .bytes()
            .all(|b| b.is_ascii_uppercase() || b.is_ascii_digit())
    {
        return Err(Reject::Garbage);
    }
    let (talker, kind) = addr.split_at(2);
    Ok(Parsed {
        talker,
        kind,
        fields: parts.collect(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn checksums_of_published_sentences() {
        // Checked by pynmea2, pynmeagps, gpsd and Signal K (shared/notes/nmea-hil.md):
        assert_eq!(frame('$', "HEHDT,090.5,T"), "$HEHDT,090.5,T*23\r\n");
        // Signal K's APB and gpsd's test GGA, as their programs wrote them.
        assert_eq!(
            frame('$', "IIAPB,A,A,0.000,R,N,V,V,76,T,,76,T,76,T"),
            "$IIAPB,A,A,0.000,R,N,V,V,76,T,,76,T,76,T*34\r\n"
        );
        assert_eq!(
            frame(
                '$',
                "GPGGA,120000.00,3650.0000,N,07550.0000,W,1,10,0.9,5.0,M,-35.0,M,,"
            ),
            "$GPGGA,120000.00,3650.0000,N,07550.0000,W,1,10,0.9,5.0,M,-35.0,M,,*5C\r\n"
        );
    }

    #[test]
    fn bad_lines_are_told_apart() {
        assert_eq!(parse(b"$HEHDT,090.5,T*24").unwrap_err(), Reject::Checksum);
        assert_eq!(parse(b"$HEHDT,090.5,T").unwrap_err(), Reject::Garbage);
        assert_eq!(parse(b"hello").unwrap_err(), Reject::Garbage);
        assert_eq!(parse(b"").unwrap_err(), Reject::Garbage);
        assert_eq!(parse(b"$HE\xffDT*00").unwrap_err(), Reject::Binary);
        assert_eq!(parse(&[b'$'; 81]).unwrap_err(), Reject::Overlong);
        assert_eq!(parse(b"$HEHDT,090.5,T*2G").unwrap_err(), Reject::Garbage);
        // A lower-case address, with its checksum right: not a sentence
        // (IEC 61162-1 addresses are upper case), so garbage, not unknown.
        let lower = frame('$', "iiror,-5.0,A,,V,B");
        assert_eq!(parse(lower.as_bytes()).unwrap_err(), Reject::Garbage);
        let mixed = frame('$', "IIRor,-5.0,A,,V,B");
        assert_eq!(parse(mixed.as_bytes()).unwrap_err(), Reject::Garbage);
        // Proprietary and digit-bearing addresses still parse.
        assert_eq!(
            parse(frame('$', "PGRME,1,M").as_bytes()).unwrap().kind,
            "RME"
        );
        let p = parse(b"$IIROR,-5.0,A,,V,B*30\r\n").unwrap();
        assert_eq!((p.talker, p.kind), ("II", "ROR"));
        assert_eq!(p.fields, vec!["-5.0", "A", "", "V", "B"]);
    }
}
