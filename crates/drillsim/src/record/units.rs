//! The units a rig's log uses, and their conversion to SI.
//!
//! A unit is named as the log's header or the user spells it (`rpm`, `kN.m`, `klbf`, …):
//! case matters only where SI does (`mA` is not `MA`), and `·`, `*` and `-` between factors
//! are the same as `.` (`kN·m`, `kN*m`, `kN-m`). Each unit belongs to one [`Quantity`], so a
//! torque column mapped with `rpm` is refused with the units it could have had.

use std::fmt;

/// What a unit measures.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Quantity {
    /// Time (s).
    Time,
    /// Angle (rad).
    Angle,
    /// Angular speed (rad/s).
    AngularSpeed,
    /// Torque (N m).
    Torque,
    /// Force (N).
    Force,
    /// Length (m).
    Length,
    /// Linear speed (m/s).
    Speed,
    /// Electric current (A).
    Current,
    /// Voltage (V).
    Voltage,
    /// Pressure (Pa).
    Pressure,
    /// Volumetric flow (m³/s).
    Flow,
}

impl Quantity {
    /// Its name in messages.
    pub fn name(self) -> &'static str {
        match self {
            Quantity::Time => "a time",
            Quantity::Angle => "an angle",
            Quantity::AngularSpeed => "an angular speed",
            Quantity::Torque => "a torque",
            Quantity::Force => "a force",
            Quantity::Length => "a length",
            Quantity::Speed => "a speed",
            Quantity::Current => "a current",
            Quantity::Voltage => "a voltage",
            Quantity::Pressure => "a pressure",
            Quantity::Flow => "a flow rate",
        }
    }

    /// The units of this quantity, as they are spelled.
    pub fn units(self) -> Vec<&'static str> {
        UNITS
            .iter()
            .filter(|u| u.1 == self)
            .map(|u| u.0[0])
            .collect()
    }
}

/// A unit: what it measures and its factor to SI (value in SI = factor × value).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Unit {
    /// The unit as first spelled in the table below.
    pub name: &'static str,
    /// What it measures.
    pub quantity: Quantity,
    /// SI value of one unit.
    pub factor: f64,
}

impl fmt::Display for Unit {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name)
    }
}

const LBF: f64 = 4.448_221_615_260_5;
const FT: f64 = 0.3048;
const G0: f64 = 9.806_65;
const US_GAL: f64 = 3.785_411_784e-3;
const PI: f64 = std::f64::consts::PI;

/// Spellings (the first is the name), quantity, SI factor.
const UNITS: &[(&[&str], Quantity, f64)] = &[
    (&["s", "sec"], Quantity::Time, 1.0),
    (&["ms"], Quantity::Time, 1e-3),
    (&["min"], Quantity::Time, 60.0),
    (&["h", "hr"], Quantity::Time, 3600.0),
    (&["rad"], Quantity::Angle, 1.0),
    (&["deg", "°"], Quantity::Angle, PI / 180.0),
    (&["rev", "turn"], Quantity::Angle, 2.0 * PI),
    (&["rad/s"], Quantity::AngularSpeed, 1.0),
    (
        &["rpm", "rev/min", "1/min"],
        Quantity::AngularSpeed,
        PI / 30.0,
    ),
    (&["deg/s"], Quantity::AngularSpeed, PI / 180.0),
    (&["hz", "rev/s"], Quantity::AngularSpeed, 2.0 * PI),
    (&["N.m", "Nm"], Quantity::Torque, 1.0),
    (&["kN.m", "kNm"], Quantity::Torque, 1e3),
    (&["ft.lbf", "lbf.ft", "ftlbf"], Quantity::Torque, FT * LBF),
    (
        &["kft.lbf", "klbf.ft", "kftlbf", "kft.lb"],
        Quantity::Torque,
        1e3 * FT * LBF,
    ),
    (&["N"], Quantity::Force, 1.0),
    (&["kN"], Quantity::Force, 1e3),
    (&["MN"], Quantity::Force, 1e6),
    (&["lbf"], Quantity::Force, LBF),
    (&["klbf", "kip", "klb"], Quantity::Force, 1e3 * LBF),
    (
        &["tf", "tonf", "tonne-force", "t"],
        Quantity::Force,
        1e3 * G0,
    ),
    (&["kgf"], Quantity::Force, G0),
    (&["m"], Quantity::Length, 1.0),
    (&["mm"], Quantity::Length, 1e-3),
    (&["ft"], Quantity::Length, FT),
    (&["in"], Quantity::Length, 0.0254),
    (&["m/s"], Quantity::Speed, 1.0),
    (&["m/h", "m/hr"], Quantity::Speed, 1.0 / 3600.0),
    (&["ft/h", "ft/hr"], Quantity::Speed, FT / 3600.0),
    (&["ft/s"], Quantity::Speed, FT),
    (&["mm/s"], Quantity::Speed, 1e-3),
    (&["A"], Quantity::Current, 1.0),
    (&["kA"], Quantity::Current, 1e3),
    (&["mA"], Quantity::Current, 1e-3),
    (&["V"], Quantity::Voltage, 1.0),
    (&["kV"], Quantity::Voltage, 1e3),
    (&["Pa"], Quantity::Pressure, 1.0),
    (&["kPa"], Quantity::Pressure, 1e3),
    (&["MPa"], Quantity::Pressure, 1e6),
    (&["bar"], Quantity::Pressure, 1e5),
    (&["psi"], Quantity::Pressure, LBF / (0.0254 * 0.0254)),
    (&["m3/s", "m^3/s"], Quantity::Flow, 1.0),
    (&["m3/min", "m^3/min"], Quantity::Flow, 1.0 / 60.0),
    (&["l/s", "L/s"], Quantity::Flow, 1e-3),
    (&["l/min", "L/min", "lpm"], Quantity::Flow, 1e-3 / 60.0),
    (&["gpm", "gal/min", "usgpm"], Quantity::Flow, US_GAL / 60.0),
];

/// A unit not in the table.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("unknown unit `{0}` (units: {list})", list = all_units())]
pub struct UnknownUnit(pub String);

fn all_units() -> String {
    UNITS.iter().map(|u| u.0[0]).collect::<Vec<_>>().join(", ")
}

/// The unit spelled `text`.
pub fn parse(text: &str) -> Result<Unit, UnknownUnit> {
    let norm: String = text
        .trim()
        .chars()
        .map(|c| match c {
            '·' | '*' | '-' | '⋅' => '.',
            '²' => '2',
            '³' => '3',
            c => c,
        })
        .collect();
    let norm = norm.replace(' ', ".");
    let same = |spelling: &str| {
        spelling == norm
            // Case-blind only where it cannot mix up a prefix (m/M) or a unit (t/T).
            || (spelling.eq_ignore_ascii_case(&norm)
                && !spelling.starts_with(['m', 'M'])
                && spelling.len() > 1)
    };
    // "tonne-force" normalises to "tonne.force".
    let unit = UNITS
        .iter()
        .find(|u| u.0.iter().any(|s| same(&s.replace('-', "."))))
        .ok_or_else(|| UnknownUnit(text.trim().to_string()))?;
    Ok(Unit {
        name: unit.0[0],
        quantity: unit.1,
        factor: unit.2,
    })
}

/// The SI unit of a quantity.
pub fn si(q: Quantity) -> Unit {
    let u = UNITS
        .iter()
        .find(|u| u.1 == q && u.2 == 1.0)
        .expect("every quantity has its SI unit in the table");
    Unit {
        name: u.0[0],
        quantity: q,
        factor: 1.0,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn to_si(value: f64, unit: &str) -> f64 {
        value * parse(unit).unwrap().factor
    }

    #[test]
    fn rig_units_convert_to_si() {
        let close = |a: f64, b: f64| (a - b).abs() <= 1e-12 * b.abs().max(1.0);
        assert!(close(to_si(60.0, "rpm"), 2.0 * PI));
        assert!(close(to_si(1.0, "kN·m"), 1000.0));
        assert!(close(to_si(1.0, "kN-m"), 1000.0));
        // 1 ft·lbf = 1.3558179483314004 N m (NIST).
        assert!(close(to_si(1.0, "ft.lbf"), 1.355_817_948_331_400_4));
        assert!(close(to_si(10.0, "kft.lbf"), 13_558.179_483_314_004));
        assert!(close(to_si(1.0, "klbf"), 4_448.221_615_260_5));
        assert!(close(to_si(1.0, "tf"), 9806.65));
        assert!(close(to_si(1.0, "tonne-force"), 9806.65));
        // 1 psi = 6894.757293168361 Pa.
        assert!(close(to_si(1.0, "psi"), 6_894.757_293_168_361));
        assert!(close(to_si(1.0, "bar"), 1e5));
        assert!(close(to_si(36.0, "m/h"), 0.01));
        assert!(close(to_si(3600.0, "ft/h"), 0.3048));
        assert!(close(to_si(1.0, "gpm"), 6.309_019_64e-5));
        assert!(close(to_si(2.0, "ms"), 2e-3));
    }

    #[test]
    fn prefixes_keep_their_case_and_units_name_their_quantity() {
        assert_eq!(parse("mA").unwrap().factor, 1e-3);
        assert!(parse("MA").is_err());
        assert_eq!(parse("RPM").unwrap().name, "rpm");
        assert_eq!(parse("KLBF").unwrap().name, "klbf");
        assert_eq!(parse("MN").unwrap().factor, 1e6);
        assert_eq!(parse("rpm").unwrap().quantity, Quantity::AngularSpeed);
        assert_eq!(parse("kNm").unwrap().quantity, Quantity::Torque);
        let e = parse("furlong/fortnight").unwrap_err().to_string();
        assert!(e.contains("furlong/fortnight") && e.contains("rpm"), "{e}");
        assert!(Quantity::Torque.units().contains(&"kft.lbf"));
        assert_eq!(si(Quantity::Force).name, "N");
    }
}
