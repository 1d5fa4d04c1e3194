//! Where live data comes from, as one text both the GUI and the CLI use:
//! `serial:/dev/ttyUSB0@115200`, `udp:127.0.0.1:5555` (bind address and port),
//! `tcp:192.168.1.20:5555` (connect as a client), `sim` (the simulator),
//! `replay:FILE[@SPEED]` (a recording played as a live stream, real time or faster),
//! `xsens:/dev/ttyUSB0[@BAUD]` (an Xsens MTi speaking its binary protocol, 115200 baud by default).

use std::net::SocketAddr;
use std::path::PathBuf;

/// A parsed source description.
#[derive(Debug, Clone, PartialEq)]
pub enum SourceSpec {
    Serial { path: String, baud: u32 },
    Udp { bind: SocketAddr },
    Tcp { connect: SocketAddr },
    Sim,
    Replay { path: PathBuf, speed: f64 },
    Xsens { path: String, baud: u32 },
}

/// An Xsens MTi's baud rate when the description gives none.
pub const XSENS_DEFAULT_BAUD: u32 = 115_200;

/// Baud rates offered in the GUI.
pub const BAUD_RATES: [u32; 8] = [9600, 19200, 38400, 57600, 115200, 230400, 460800, 921600];

/// A description that cannot be used, with what to write instead.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error(
    "source '{text}': {why} (expected serial:PORT@BAUD, udp:ADDR:PORT, tcp:HOST:PORT, sim, replay:FILE[@SPEED] or xsens:PORT[@BAUD])"
)]
pub struct SpecError {
    pub text: String,
    pub why: String,
}

impl std::str::FromStr for SourceSpec {
    type Err = SpecError;

    fn from_str(text: &str) -> Result<Self, SpecError> {
        let err = |why: String| SpecError { text: text.to_string(), why };
        let t = text.trim();
        if t == "sim" {
            return Ok(SourceSpec::Sim);
        }
        let Some((kind, rest)) = t.split_once(':') else {
            return Err(err("no kind before ':'".into()));
        };
        let addr = |rest: &str| -> Result<SocketAddr, SpecError> {
            rest.parse::<SocketAddr>().map_err(|_| err(format!("'{rest}' is not an address:port like 127.0.0.1:5555")))
        };
        match kind {
            "serial" => {
                let (path, baud) = rest
                    .rsplit_once('@')
                    .ok_or_else(|| err("a serial source needs @BAUD, e.g. serial:/dev/ttyUSB0@115200".into()))?;
                if path.is_empty() {
                    return Err(err("the serial port is missing".into()));
                }
                let baud: u32 = baud.parse().map_err(|_| err(format!("'{baud}' is not a baud rate")))?;
                if baud == 0 {
                    return Err(err("the baud rate must be positive".into()));
                }
                Ok(SourceSpec::Serial { path: path.to_string(), baud })
            }
            "xsens" => {
                let (path, baud) = match rest.rsplit_once('@') {
                    Some((p, b)) => (p, b.parse::<u32>().map_err(|_| err(format!("'{b}' is not a baud rate")))?),
                    None => (rest, XSENS_DEFAULT_BAUD),
                };
                if path.is_empty() {
                    return Err(err("the serial port is missing".into()));
                }
                if baud == 0 {
                    return Err(err("the baud rate must be positive".into()));
                }
                Ok(SourceSpec::Xsens { path: path.to_string(), baud })
            }
            "udp" => Ok(SourceSpec::Udp { bind: addr(rest)? }),
            "tcp" => Ok(SourceSpec::Tcp { connect: addr(rest)? }),
            "replay" => {
                let (path, speed) = match rest.rsplit_once('@') {
                    Some((p, s)) => (p, s.parse::<f64>().map_err(|_| err(format!("'{s}' is not a speed factor")))?),
                    None => (rest, 1.0),
                };
                if path.is_empty() {
                    return Err(err("the file is missing".into()));
                }
                if !(speed.is_finite() && speed > 0.0) {
                    return Err(err("the speed must be a positive factor".into()));
                }
                Ok(SourceSpec::Replay { path: path.into(), speed })
            }
            other => Err(err(format!("unknown kind '{other}'"))),
        }
    }
}

impl std::fmt::Display for SourceSpec {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            SourceSpec::Serial { path, baud } => write!(f, "serial:{path}@{baud}"),
            SourceSpec::Udp { bind } => write!(f, "udp:{bind}"),
            SourceSpec::Tcp { connect } => write!(f, "tcp:{connect}"),
            SourceSpec::Sim => write!(f, "sim"),
            SourceSpec::Replay { path, speed } => write!(f, "replay:{}@{speed}", path.display()),
            SourceSpec::Xsens { path, baud } => write!(f, "xsens:{path}@{baud}"),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parses_and_prints_every_kind() {
        for t in [
            "serial:/dev/ttyUSB0@115200",
            "udp:127.0.0.1:5555",
            "tcp:192.168.1.20:5555",
            "sim",
            "replay:rec.csv@4",
            "xsens:/dev/ttyUSB0@921600",
        ] {
            let s: SourceSpec = t.parse().unwrap();
            assert_eq!(s.to_string(), t);
        }
        assert_eq!(
            "replay:a.csv".parse::<SourceSpec>().unwrap(),
            SourceSpec::Replay { path: "a.csv".into(), speed: 1.0 }
        );
    }

    #[test]
    fn errors_say_what_is_wrong() {
        let e = |t: &str| t.parse::<SourceSpec>().unwrap_err().to_string();
        assert!(e("serial:/dev/ttyUSB0").contains("needs @BAUD"));
        assert!(e("serial:/dev/x@fast").contains("'fast' is not a baud rate"));
        assert!(e("udp:localhost").contains("not an address:port"));
        assert!(e("bluetooth:x").contains("unknown kind 'bluetooth'"));
        assert!(e("replay:f.csv@-1").contains("positive"));
        assert_eq!(
            "xsens:/dev/ttyUSB0".parse::<SourceSpec>().unwrap(),
            SourceSpec::Xsens { path: "/dev/ttyUSB0".into(), baud: 115_200 }
        );
        assert!(e("xsens:@115200").contains("port is missing"));
        assert!(e("nonsense").contains("expected serial:PORT@BAUD"));
    }
}
