//! Physical dimensions and the unit suffixes of the language. Every value is converted to SI
//! when checked; angles are dimensionless (rad), as in SI.

use std::fmt;

/// Exponents of the SI base dimensions mass, length, time and current: `[M, L, T, I]`.
#[derive(Clone, Copy, PartialEq, Eq, Hash, Debug, Default)]
pub struct Dim(pub [i8; 4]);

impl Dim {
    pub const NONE: Dim = Dim([0, 0, 0, 0]);
    pub const MASS: Dim = Dim([1, 0, 0, 0]);
    pub const LENGTH: Dim = Dim([0, 1, 0, 0]);
    pub const TIME: Dim = Dim([0, 0, 1, 0]);
    /// Acceleration, m/s² (gravity).
    pub const ACCELERATION: Dim = Dim([0, 1, -2, 0]);
    pub const INERTIA: Dim = Dim([1, 2, 0, 0]);
    pub const FORCE: Dim = Dim([1, 1, -2, 0]);
    pub const TORQUE: Dim = Dim([1, 2, -2, 0]);
    /// Rotational damping, N·m·s/rad.
    pub const ROT_DAMPING: Dim = Dim([1, 2, -1, 0]);

    pub fn pow(self, n: i32) -> Dim {
        let n = n.clamp(-100, 100) as i8;
        Dim(std::array::from_fn(|i| self.0[i].saturating_mul(n)))
    }
    /// The square root, if every exponent is even.
    pub fn sqrt(self) -> Option<Dim> {
        self.0
            .iter()
            .all(|e| e % 2 == 0)
            .then(|| Dim(self.0.map(|e| e / 2)))
    }
    pub fn is_none(self) -> bool {
        self == Dim::NONE
    }
}

impl std::ops::Mul for Dim {
    type Output = Dim;
    fn mul(self, o: Dim) -> Dim {
        Dim(std::array::from_fn(|i| self.0[i].saturating_add(o.0[i])))
    }
}

impl std::ops::Div for Dim {
    type Output = Dim;
    fn div(self, o: Dim) -> Dim {
        Dim(std::array::from_fn(|i| self.0[i].saturating_sub(o.0[i])))
    }
}

impl fmt::Display for Dim {
    /// `kg*m^2/s`, or `1` when dimensionless.
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        const NAMES: [&str; 4] = ["kg", "m", "s", "A"];
        let part = |positive: bool| {
            let mut v = Vec::new();
            for (i, &e) in self.0.iter().enumerate() {
                let e = if positive { e } else { -e };
                if e == 1 {
                    v.push(NAMES[i].to_string());
                } else if e > 1 {
                    v.push(format!("{}^{e}", NAMES[i]));
                }
            }
            v
        };
        let (num, den) = (part(true), part(false));
        let num = if num.is_empty() {
            "1".to_string()
        } else {
            num.join("*")
        };
        match den.len() {
            0 => write!(f, "{num}"),
            1 => write!(f, "{num}/{}", den[0]),
            _ => write!(f, "{num}/({})", den.join("*")),
        }
    }
}

/// The scale to SI and the dimension of a unit name, or `None` if unknown.
pub fn unit(name: &str) -> Option<(f64, Dim)> {
    use std::f64::consts::PI;
    let n = Dim::NONE;
    Some(match name {
        "kg" => (1.0, Dim::MASS),
        "m" => (1.0, Dim::LENGTH),
        "mm" => (1e-3, Dim::LENGTH),
        "cm" => (1e-2, Dim::LENGTH),
        "km" => (1e3, Dim::LENGTH),
        "s" => (1.0, Dim::TIME),
        "ms" => (1e-3, Dim::TIME),
        "us" => (1e-6, Dim::TIME),
        "min" => (60.0, Dim::TIME),
        "h" => (3600.0, Dim::TIME),
        "Hz" => (1.0, Dim([0, 0, -1, 0])),
        "rad" => (1.0, n),
        "mrad" => (1e-3, n),
        "urad" => (1e-6, n),
        "deg" => (PI / 180.0, n),
        "arcmin" => (PI / 180.0 / 60.0, n),
        "arcsec" => (PI / 180.0 / 3600.0, n),
        "N" => (1.0, Dim::FORCE),
        "J" => (1.0, Dim::TORQUE),
        "W" => (1.0, Dim([1, 2, -3, 0])),
        "A" => (1.0, Dim([0, 0, 0, 1])),
        "V" => (1.0, Dim([1, 2, -3, -1])),
        _ => return None,
    })
}

/// Scale and dimension of a written unit (`N*m*s/rad`).
pub fn unit_of(u: &crate::ast::Unit) -> (f64, Dim) {
    let mut scale = 1.0;
    let mut dim = Dim::NONE;
    for f in &u.factors {
        let (s, d) = unit(&f.name).unwrap_or((1.0, Dim::NONE));
        let p = if f.divide { -f.power } else { f.power };
        scale *= s.powi(p);
        dim = dim * d.pow(p);
    }
    (scale, dim)
}
