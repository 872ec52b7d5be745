//! Physical quantities written as strings with units (`"7.82 um"`, `"6.3 uN/m"`,
//! `"2.2e-8 Pa s m"`), parsed to SI with a dimension check.
//!
//! A unit expression is a product of factors separated by spaces or `*`, optionally with
//! one `/` (everything after it is in the denominator); each factor is an optionally
//! prefixed symbol with an optional integer power (`um^3`, `s^-1`). Symbols: m, g, s, K,
//! N, Pa, J, Hz, rad, deg, plus `1` in denominators (`1/s`). Prefixes: p n u µ m c k M G.

use std::fmt;
use std::marker::PhantomData;

/// Exponents of (kg, m, s, K, rad).
pub type Dimension = [i8; 5];

/// A parse or dimension error, without the key (the scene loader adds file and key).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{0}")]
pub struct UnitError(pub String);

const BASES: &[(&str, f64, Dimension)] = &[
    ("m", 1.0, [0, 1, 0, 0, 0]),
    ("g", 1e-3, [1, 0, 0, 0, 0]),
    ("s", 1.0, [0, 0, 1, 0, 0]),
    ("K", 1.0, [0, 0, 0, 1, 0]),
    ("N", 1.0, [1, 1, -2, 0, 0]),
    ("Pa", 1.0, [1, -1, -2, 0, 0]),
    ("J", 1.0, [1, 2, -2, 0, 0]),
    ("Hz", 1.0, [0, 0, -1, 0, 0]),
    ("rad", 1.0, [0, 0, 0, 0, 1]),
    ("deg", std::f64::consts::PI / 180.0, [0, 0, 0, 0, 1]),
];

const PREFIXES: &[(char, f64)] = &[('p', 1e-12), ('n', 1e-9), ('u', 1e-6), ('µ', 1e-6), ('m', 1e-3), ('c', 1e-2), ('k', 1e3), ('M', 1e6), ('G', 1e9)];

fn symbol(sym: &str) -> Option<(f64, Dimension)> {
    if let Some((_, s, d)) = BASES.iter().find(|(b, _, _)| *b == sym) {
        return Some((*s, *d));
    }
    let mut chars = sym.chars();
    let first = chars.next()?;
    let rest = chars.as_str();
    let (_, p) = PREFIXES.iter().find(|(c, _)| *c == first)?;
    let (_, s, d) = BASES.iter().find(|(b, _, _)| *b == rest)?;
    Some((p * s, *d))
}

/// Parses a unit expression into (scale to SI, dimension). An empty string is dimensionless.
pub fn parse_unit(expr: &str) -> Result<(f64, Dimension), UnitError> {
    let mut scale = 1.0;
    let mut dim = [0i8; 5];
    let (num, den) = match expr.split_once('/') {
        Some((n, d)) => (n, Some(d)),
        None => (expr, None),
    };
    if den.is_some_and(|d| d.contains('/')) {
        return Err(UnitError(format!("unit `{expr}` has more than one `/`")));
    }
    for (part, sign) in [(num, 1i32), (den.unwrap_or(""), -1i32)] {
        for factor in part.split(|c: char| c == '*' || c.is_whitespace()).filter(|f| !f.is_empty()) {
            if factor == "1" {
                continue;
            }
            let (sym, pow) = match factor.split_once('^') {
                Some((s, p)) => (s, p.parse::<i32>().map_err(|_| UnitError(format!("bad power in unit factor `{factor}`")))?),
                None => (factor, 1),
            };
            let (s, d) =
                symbol(sym).ok_or_else(|| UnitError(format!("unknown unit `{sym}` (known: m g s K N Pa J Hz rad deg, prefixes p n u µ m c k M G)")))?;
            if pow.abs() > 8 {
                return Err(UnitError(format!("power {pow} in unit factor `{factor}` is out of range (|power| ≤ 8)")));
            }
            let p = pow * sign;
            scale *= s.powi(p);
            for (k, dk) in d.iter().enumerate() {
                dim[k] += dk * p as i8;
            }
        }
    }
    Ok((scale, dim))
}

/// Splits `"7.82 um"` / `"7.82um"` into the number and the unit expression.
pub fn split_value(text: &str) -> Result<(f64, &str), UnitError> {
    let t = text.trim();
    let end = t
        .char_indices()
        .find(|&(i, c)| {
            !(c.is_ascii_digit()
                || c == '.'
                || c == '+'
                || c == '-'
                || ((c == 'e' || c == 'E') && t[i + c.len_utf8()..].starts_with(|n: char| n.is_ascii_digit() || n == '-' || n == '+')))
        })
        .map(|(i, _)| i)
        .unwrap_or(t.len());
    let number: f64 = t[..end].parse().map_err(|_| UnitError(format!("`{text}` does not start with a number")))?;
    Ok((number, t[end..].trim()))
}

/// A kind of physical quantity: its dimension, a name and what the user may write.
pub trait Kind {
    /// Exponents of (kg, m, s, K, rad).
    const DIM: Dimension;
    /// Human name used in error messages ("length").
    const NAME: &'static str;
    /// Examples of accepted values ("7.82 um, 0.5 mm").
    const EXAMPLES: &'static str;
    /// Whether a bare number (no unit) is accepted (only for dimensionless kinds).
    const BARE_NUMBER_OK: bool = false;
}

macro_rules! kinds {
    ($($(#[$doc:meta])* $ty:ident = $dim:expr, $name:expr, $ex:expr;)*) => {$(
        $(#[$doc])*
        #[derive(Debug, Clone, Copy, PartialEq)]
        pub struct $ty;
        impl Kind for $ty {
            const DIM: Dimension = $dim;
            const NAME: &'static str = $name;
            const EXAMPLES: &'static str = $ex;
        }
    )*};
}

kinds! {
    /// Metres.
    LengthK = [0, 1, 0, 0, 0], "length", "\"7.82 um\", \"0.2 um\", \"1 mm\"";
    /// Square metres.
    AreaK = [0, 2, 0, 0, 0], "area", "\"135 um^2\"";
    /// Cubic metres.
    VolumeK = [0, 3, 0, 0, 0], "volume", "\"94 um^3\"";
    /// Seconds.
    TimeK = [0, 0, 1, 0, 0], "time", "\"0.1 ms\", \"2 us\", \"1 s\"";
    /// Newtons.
    ForceK = [1, 1, -2, 0, 0], "force", "\"200 pN\"";
    /// Joules.
    EnergyK = [1, 2, -2, 0, 0], "energy", "\"3.0e-19 J\", \"4.1 pN um\"";
    /// Kelvin.
    TemperatureK = [0, 0, 0, 1, 0], "temperature", "\"298 K\"";
    /// N/m: surface tension, shear and area moduli, spring stiffness.
    ModulusK = [1, 0, -2, 0, 0], "2-D modulus or stiffness (N/m)", "\"6.3 uN/m\", \"4.1124 pN/um\", \"2.36e-4 N/m\"";
    /// Pa = J/m³: pressure, volume modulus.
    PressureK = [1, -1, -2, 0, 0], "pressure or energy density (Pa = J/m^3)", "\"248.5 Pa\", \"248.5 J/m^3\"";
    /// Pa·s.
    ViscosityK = [1, -1, -1, 0, 0], "dynamic viscosity", "\"1.2 mPa s\", \"6 mPa s\"";
    /// Pa·s·m.
    SurfaceViscosityK = [1, 0, -1, 0, 0], "surface (membrane) viscosity", "\"2.2e-8 Pa s m\"";
    /// Radians.
    AngleK = [0, 0, 0, 0, 1], "angle", "\"6.96 deg\", \"0.12 rad\"";
    /// m/s.
    VelocityK = [0, 1, -1, 0, 0], "velocity", "\"2 mm/s\"";
    /// kg/m³.
    DensityK = [1, -3, 0, 0, 0], "mass density", "\"1000 kg/m^3\", \"1.025 g/cm^3\"";
    /// 1/m³.
    NumberDensityK = [0, -3, 0, 0, 0], "number density", "\"1 /um^3\"";
    /// 1/s: shear rate.
    RateK = [0, 0, -1, 0, 0], "rate (1/s)", "\"100 1/s\", \"100 Hz\"";
}

/// A quantity of kind `K`, stored in SI. Deserialises from a string with a unit and
/// serialises back to `"<value> <SI unit>"` so a resolved scene is itself a valid scene.
#[derive(Clone, Copy, PartialEq)]
pub struct Quantity<K: Kind> {
    si: f64,
    _kind: PhantomData<K>,
}

impl<K: Kind> fmt::Debug for Quantity<K> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}", self)
    }
}

impl<K: Kind> Quantity<K> {
    /// A quantity from its SI value.
    pub fn from_si(si: f64) -> Self {
        Quantity { si, _kind: PhantomData }
    }
    /// The SI value.
    pub fn si(&self) -> f64 {
        self.si
    }
    /// Parses `text`, checking the dimension against `K`.
    pub fn parse(text: &str) -> Result<Self, UnitError> {
        let accepted = || format!("expected a {} such as {}", K::NAME, K::EXAMPLES);
        let (number, unit) = split_value(text).map_err(|e| UnitError(format!("{e}; {}", accepted())))?;
        if unit.is_empty() && !(K::BARE_NUMBER_OK || K::DIM == [0; 5]) {
            return Err(UnitError(format!("`{text}` has no unit; {}", accepted())));
        }
        let (scale, dim) = parse_unit(unit).map_err(|e| UnitError(format!("{e}; {}", accepted())))?;
        if dim != K::DIM {
            return Err(UnitError(format!("`{text}` has the wrong dimension; {}", accepted())));
        }
        if !number.is_finite() {
            return Err(UnitError(format!("`{text}` is not a finite number")));
        }
        Ok(Self::from_si(number * scale))
    }
    /// The SI unit written out for serialisation.
    fn si_unit() -> String {
        const SYMS: [&str; 5] = ["kg", "m", "s", "K", "rad"];
        let mut num = Vec::new();
        let mut den = Vec::new();
        for (k, &e) in K::DIM.iter().enumerate() {
            let s = |p: i8| if p == 1 { SYMS[k].to_string() } else { format!("{}^{}", SYMS[k], p) };
            if e > 0 {
                num.push(s(e));
            } else if e < 0 {
                den.push(s(-e));
            }
        }
        match (num.is_empty(), den.is_empty()) {
            (_, true) => num.join(" "),
            (true, false) => format!("1/{}", den.join(" ")),
            (false, false) => format!("{}/{}", num.join(" "), den.join(" ")),
        }
    }
}

impl<K: Kind> fmt::Display for Quantity<K> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{:e} {}", self.si, Self::si_unit())
    }
}

impl<'de, K: Kind> serde::Deserialize<'de> for Quantity<K> {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        #[derive(serde::Deserialize)]
        #[serde(untagged)]
        enum Raw {
            Text(String),
            Number(f64),
        }
        match Raw::deserialize(d) {
            Ok(Raw::Text(text)) => Quantity::parse(&text).map_err(|e| serde::de::Error::custom(e.0)),
            Ok(Raw::Number(n)) => {
                Err(serde::de::Error::custom(format!("the number {n} has no unit: write a {} as a string with its unit, such as {}", K::NAME, K::EXAMPLES)))
            }
            Err(_) => Err(serde::de::Error::custom(format!("expected a string with a unit: a {} such as {}", K::NAME, K::EXAMPLES))),
        }
    }
}

impl<K: Kind> serde::Serialize for Quantity<K> {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        s.serialize_str(&self.to_string())
    }
}

/// Length in metres.
pub type Length = Quantity<LengthK>;
/// Area in m².
pub type Area = Quantity<AreaK>;
/// Volume in m³.
pub type Volume = Quantity<VolumeK>;
/// Time in seconds.
pub type Time = Quantity<TimeK>;
/// Force in newtons.
pub type Force = Quantity<ForceK>;
/// Energy in joules.
pub type Energy = Quantity<EnergyK>;
/// Temperature in kelvin.
pub type Temperature = Quantity<TemperatureK>;
/// 2-D modulus or stiffness in N/m.
pub type Modulus = Quantity<ModulusK>;
/// Pressure or energy density in Pa.
pub type Pressure = Quantity<PressureK>;
/// Dynamic viscosity in Pa·s.
pub type Viscosity = Quantity<ViscosityK>;
/// Surface viscosity in Pa·s·m.
pub type SurfaceViscosity = Quantity<SurfaceViscosityK>;
/// Angle in radians.
pub type Angle = Quantity<AngleK>;
/// Velocity in m/s.
pub type Velocity = Quantity<VelocityK>;
/// Mass density in kg/m³.
pub type Density = Quantity<DensityK>;
/// Number density in 1/m³.
pub type NumberDensity = Quantity<NumberDensityK>;
/// Rate in 1/s (shear rate).
pub type Rate = Quantity<RateK>;

/// Boltzmann's constant (J/K, exact in SI 2019).
pub const BOLTZMANN: f64 = 1.380_649e-23;

#[cfg(test)]
mod tests {
    use super::*;

    fn close(a: f64, b: f64) -> bool {
        (a - b).abs() <= 1e-12 * b.abs().max(1e-300)
    }

    #[test]
    fn parses_the_units_scenes_use() {
        assert!(close(Length::parse("7.82 um").unwrap().si(), 7.82e-6));
        assert!(close(Length::parse("7.82um").unwrap().si(), 7.82e-6));
        assert!(close(Length::parse("7.82 µm").unwrap().si(), 7.82e-6));
        assert!(close(Force::parse("200 pN").unwrap().si(), 200e-12));
        assert!(close(Viscosity::parse("22 mPa s").unwrap().si(), 22e-3));
        assert!(close(Temperature::parse("298 K").unwrap().si(), 298.0));
        assert!(close(Modulus::parse("6.3 uN/m").unwrap().si(), 6.3e-6));
        assert!(close(Modulus::parse("4.1124 pN/um").unwrap().si(), 4.1124e-6));
        assert!(close(Pressure::parse("248.5 J/m^3").unwrap().si(), 248.5));
        assert!(close(SurfaceViscosity::parse("2.2e-8 Pa s m").unwrap().si(), 2.2e-8));
        assert!(close(Energy::parse("3.0e-19 J").unwrap().si(), 3.0e-19));
        assert!(close(Energy::parse("4 pN um").unwrap().si(), 4e-18));
        assert!(close(Angle::parse("180 deg").unwrap().si(), std::f64::consts::PI));
        assert!(close(Velocity::parse("2 mm/s").unwrap().si(), 2e-3));
        assert!(close(NumberDensity::parse("1 /um^3").unwrap().si(), 1e18));
        assert!(close(Density::parse("1000 kg/m^3").unwrap().si(), 1000.0));
        assert!(close(Density::parse("1.025 g/cm^3").unwrap().si(), 1025.0));
        assert!(close(Time::parse("1e-3 s").unwrap().si(), 1e-3));
    }

    #[test]
    fn rejects_missing_unknown_and_wrong_dimension_units() {
        let e = Length::parse("7.82").unwrap_err().0;
        assert!(e.contains("no unit") && e.contains("length"), "{e}");
        let e = Length::parse("7.82 furlong").unwrap_err().0;
        assert!(e.contains("unknown unit `furlong`"), "{e}");
        let e = Length::parse("7.82 pN").unwrap_err().0;
        assert!(e.contains("wrong dimension") && e.contains("um"), "{e}");
        assert!(Length::parse("um").is_err());
    }

    #[test]
    fn display_round_trips() {
        let q = Modulus::parse("6.3 uN/m").unwrap();
        assert_eq!(Modulus::parse(&q.to_string()).unwrap(), q);
        let q = SurfaceViscosity::parse("2.2e-8 Pa s m").unwrap();
        assert_eq!(SurfaceViscosity::parse(&q.to_string()).unwrap(), q);
        let q = NumberDensity::parse("3 /um^3").unwrap();
        assert_eq!(NumberDensity::parse(&q.to_string()).unwrap(), q);
    }
}
