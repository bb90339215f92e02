//! Magnetic declination from the World Magnetic Model, thesis section 3.2.2.
//!
//! Input: geodetic latitude and longitude in degrees (WGS 84) and a calendar date. Output: the
//! declination `D` in radians, positive when magnetic north lies east of true north, at sea
//! level (0 m above the WGS 84 ellipsoid; the vehicle's few tens of metres of depth change `D`
//! by far less than the model's own uncertainty).
//!
//! The model is NOAA/BGS's World Magnetic Model as implemented by the `world_magnetic_model`
//! crate (coefficients compiled in, WMM2020 for 2020-01-01..2024-12-31 and WMM2025 for
//! 2025-01-01..2029-12-31). The thesis used the IGRF (its ref. \[9\]); WMM and IGRF agree on the
//! declination to well within a degree at the thesis' site. A date outside the bundled models
//! is a typed error ([`DeclinationError::OutsideModelValidity`]), never an extrapolation.
//!
//! The compass measures the **magnetic** heading `ψ_m = wrap(ψ − D)` (see
//! [`crate::suite`]); an estimator compensates by adding `D` back.
//!
//! The thesis' site is UNIS, Svalbard: 78° N, 15.5° E ([`THESIS_SITE_LAT_DEG`],
//! [`THESIS_SITE_LON_DEG`]); the thesis states no date, floe uses [`THESIS_DATE`]
//! (2020-06-01, the month the thesis was handed in).

use serde::{Deserialize, Serialize};
use std::fmt;
use thiserror::Error;
use world_magnetic_model::time::{Date, Month};
use world_magnetic_model::uom::si::angle::{degree, radian};
use world_magnetic_model::uom::si::f32::{Angle, Length};
use world_magnetic_model::uom::si::length::meter;
use world_magnetic_model::GeomagneticField;

/// Latitude of the thesis' site (UNIS, Svalbard), degrees north (section 3.2.2).
pub const THESIS_SITE_LAT_DEG: f64 = 78.0;
/// Longitude of the thesis' site (UNIS, Svalbard), degrees east (section 3.2.2).
pub const THESIS_SITE_LON_DEG: f64 = 15.5;
/// floe's date for the thesis scenarios (the thesis states none): 2020-06-01.
pub const THESIS_DATE: CalendarDate = CalendarDate::new(2020, 6, 1);

/// A Gregorian calendar date.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CalendarDate {
    /// Year, e.g. 2020.
    pub year: i32,
    /// Month 1..=12.
    pub month: u8,
    /// Day of month 1..=31.
    pub day: u8,
}

impl CalendarDate {
    /// `year-month-day`.
    pub const fn new(year: i32, month: u8, day: u8) -> Self {
        Self { year, month, day }
    }

    fn from_date(d: Date) -> Self {
        Self::new(d.year(), u8::from(d.month()), d.day())
    }

    fn to_date(self) -> Result<Date, DeclinationError> {
        let invalid = DeclinationError::InvalidDate { date: self };
        let month = Month::try_from(self.month).map_err(|_| invalid.clone())?;
        Date::from_calendar_date(self.year, month, self.day).map_err(|_| invalid)
    }
}

impl fmt::Display for CalendarDate {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{:04}-{:02}-{:02}", self.year, self.month, self.day)
    }
}

/// Why no declination could be computed.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum DeclinationError {
    /// Not a calendar date (month 13, 30 February, ...).
    #[error("declination date {date}: not a valid calendar date")]
    InvalidDate {
        /// The date as given.
        date: CalendarDate,
    },
    /// The date is outside every bundled World Magnetic Model epoch.
    #[error(
        "declination date {date}: outside the World Magnetic Model's validity ({min} to {max}); \
         choose a scenario date in that range"
    )]
    OutsideModelValidity {
        /// The date as given.
        date: CalendarDate,
        /// First valid day.
        min: CalendarDate,
        /// Last valid day.
        max: CalendarDate,
    },
    /// Latitude not in [−90°, 90°] or not finite.
    #[error("declination latitude = {lat_deg}: expected -90 to 90 deg")]
    InvalidLatitude {
        /// The latitude as given, degrees.
        lat_deg: f64,
    },
    /// Height outside the model's −1 km..850 km or not finite.
    #[error(
        "declination height = {height_m} m: expected -1000 to 850000 m above the WGS 84 ellipsoid"
    )]
    InvalidHeight {
        /// The height as given, m.
        height_m: f64,
    },
    /// Longitude not in [−180°, 180°] or not finite.
    #[error("declination longitude = {lon_deg}: expected -180 to 180 deg")]
    InvalidLongitude {
        /// The longitude as given, degrees.
        lon_deg: f64,
    },
}

/// Magnetic declination in radians (positive east) at geodetic `lat_deg`, `lon_deg` (WGS 84,
/// degrees) on `date`, at sea level, from the World Magnetic Model (section 3.2.2).
pub fn declination_rad(
    lat_deg: f64,
    lon_deg: f64,
    date: CalendarDate,
) -> Result<f64, DeclinationError> {
    declination_rad_at_height(lat_deg, lon_deg, 0.0, date)
}

/// As [`declination_rad`] at `height_m` above the WGS 84 ellipsoid.
pub fn declination_rad_at_height(
    lat_deg: f64,
    lon_deg: f64,
    height_m: f64,
    date: CalendarDate,
) -> Result<f64, DeclinationError> {
    let d = date.to_date()?;
    let field = GeomagneticField::new(
        Length::new::<meter>(height_m as f32),
        Angle::new::<degree>(lat_deg as f32),
        Angle::new::<degree>(lon_deg as f32),
        d,
    )
    .map_err(|e| match e {
        world_magnetic_model::Error::DateOutsideOfValidityRange { min_date, max_date } => {
            DeclinationError::OutsideModelValidity {
                date,
                min: CalendarDate::from_date(min_date),
                max: CalendarDate::from_date(max_date),
            }
        }
        world_magnetic_model::Error::InvalidLatitude => {
            DeclinationError::InvalidLatitude { lat_deg }
        }
        world_magnetic_model::Error::InvalidLongitude => {
            DeclinationError::InvalidLongitude { lon_deg }
        }
        world_magnetic_model::Error::HeightOutsideOfValidityRange { .. } => {
            DeclinationError::InvalidHeight { height_m }
        }
    })?;
    Ok(f64::from(field.declination().get::<radian>()))
}
