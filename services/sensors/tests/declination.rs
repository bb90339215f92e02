//! Magnetic declination (thesis section 3.2.2) against the World Magnetic Model's published
//! test values and an independent f64 synthesis at the thesis' site.
//!
//! Published values: WMM2020 and WMM2025 Technical Reports (NOAA NCEI / BGS), Table 6 "test
//! values", declination D in degrees, rounded to 0.01° (the same table the
//! `world_magnetic_model` crate checks in its `test_wmm_tr_table_6_elements`):
//!
//! | model | decimal year | h (km) | lat | lon | D (°) |
//! |---|---|---|---|---|---|
//! | WMM2020 | 2020.0 | 0 | 80 | 0 | −1.28 |
//! | WMM2020 | 2020.0 | 0 | 0 | 120 | 0.16 |
//! | WMM2020 | 2020.0 | 0 | −80 | 240 | 69.36 |
//! | WMM2020 | 2020.0 | 100 | 80 | 0 | −1.70 |
//! | WMM2020 | 2022.5 | 0 | 80 | 0 | 0.01 |
//! | WMM2020 | 2022.5 | 0 | 0 | 120 | −0.06 |
//! | WMM2020 | 2022.5 | 0 | −80 | 240 | 69.13 |
//! | WMM2025 | 2025.0 | 0 | 80 | 0 | 1.28 |
//! | WMM2025 | 2025.0 | 0 | 0 | 120 | −0.16 |
//! | WMM2025 | 2025.0 | 0 | −80 | 240 | 68.78 |
//! | WMM2025 | 2025.0 | 100 | 80 | 0 | 0.85 |
//! | WMM2025 | 2027.5 | 0 | 80 | 0 | 2.59 |
//! | WMM2025 | 2027.5 | 0 | 0 | 120 | −0.24 |
//! | WMM2025 | 2027.5 | 0 | −80 | 240 | 68.49 |
//!
//! No published value exists at 78° N, 15.5° E; there the crate's value is compared with an
//! independent f64 synthesis (tests/common/wmm_reference.rs) that itself reproduces the table.

mod common;

use common::wmm_reference;
use floe_sensors::{
    declination_rad, declination_rad_at_height, CalendarDate, DeclinationError, THESIS_DATE,
    THESIS_SITE_LAT_DEG, THESIS_SITE_LON_DEG,
};

/// (model epoch, date, height m, lat, lon (−180..180), published D in degrees). Decimal year
/// x.5 is taken as 2 July (day 183 of a common year: (183 − 1)/365 = 0.4986 yr, 0.0014 yr
/// early; with |dD/dt| ≤ 0.53°/yr that shifts D by < 0.001°).
const TABLE_6: [(i32, CalendarDate, f64, f64, f64, f64); 14] = [
    (2020, CalendarDate::new(2020, 1, 1), 0.0, 80.0, 0.0, -1.28),
    (2020, CalendarDate::new(2020, 1, 1), 0.0, 0.0, 120.0, 0.16),
    (
        2020,
        CalendarDate::new(2020, 1, 1),
        0.0,
        -80.0,
        -120.0,
        69.36,
    ),
    (
        2020,
        CalendarDate::new(2020, 1, 1),
        100_000.0,
        80.0,
        0.0,
        -1.70,
    ),
    (2020, CalendarDate::new(2022, 7, 2), 0.0, 80.0, 0.0, 0.01),
    (2020, CalendarDate::new(2022, 7, 2), 0.0, 0.0, 120.0, -0.06),
    (
        2020,
        CalendarDate::new(2022, 7, 2),
        0.0,
        -80.0,
        -120.0,
        69.13,
    ),
    (2025, CalendarDate::new(2025, 1, 1), 0.0, 80.0, 0.0, 1.28),
    (2025, CalendarDate::new(2025, 1, 1), 0.0, 0.0, 120.0, -0.16),
    (
        2025,
        CalendarDate::new(2025, 1, 1),
        0.0,
        -80.0,
        -120.0,
        68.78,
    ),
    (
        2025,
        CalendarDate::new(2025, 1, 1),
        100_000.0,
        80.0,
        0.0,
        0.85,
    ),
    (2025, CalendarDate::new(2027, 7, 2), 0.0, 80.0, 0.0, 2.59),
    (2025, CalendarDate::new(2027, 7, 2), 0.0, 0.0, 120.0, -0.24),
    (
        2025,
        CalendarDate::new(2027, 7, 2),
        0.0,
        -80.0,
        -120.0,
        68.49,
    ),
];

fn day_of_year(d: CalendarDate) -> u32 {
    let leap = (d.year % 4 == 0 && d.year % 100 != 0) || d.year % 400 == 0;
    let days = [
        31,
        if leap { 29 } else { 28 },
        31,
        30,
        31,
        30,
        31,
        31,
        30,
        31,
        30,
        31,
    ];
    days[..(d.month as usize - 1)].iter().sum::<u32>() + d.day as u32
}

/// Published values are rounded to 0.01° (±0.005°); the crate synthesises in f32 (the TR
/// notes up to 0.1 nT differences, ≈ 0.001° here) and the day resolution adds < 0.001°:
/// tolerance 0.01°.
#[test]
fn matches_wmm_technical_report_table_6() {
    for (_, date, h, lat, lon, want) in TABLE_6 {
        let got = declination_rad_at_height(lat, lon, h, date)
            .unwrap()
            .to_degrees();
        assert!(
            (got - want).abs() < 0.01,
            "{date} h={h} ({lat},{lon}): {got:.4} vs {want}"
        );
    }
}

/// The independent f64 reference (same coefficients, own synthesis by finite differences of
/// the potential) must reproduce Table 6 too, or it proves nothing at UNIS.
#[test]
fn reference_synthesis_reproduces_table_6() {
    for (epoch, date, h, lat, lon, want) in TABLE_6 {
        let dt = wmm_reference::years_since(epoch, date.year, day_of_year(date));
        let got = wmm_reference::declination_deg(epoch, dt, lat, lon, h);
        assert!(
            (got - want).abs() < 0.01,
            "{date} h={h} ({lat},{lon}): {got:.4} vs {want}"
        );
    }
}

/// At the thesis' site (UNIS, 78° N, 15.5° E) for dates across both models, the crate's
/// value through `declination_rad` equals the f64 reference within 0.005° (f32 synthesis
/// error only). On the thesis date (2020-06-01) both give D = +10.02° (magnetic north east of
/// true north), which is pinned here as a regression value.
#[test]
fn unis_declination_matches_independent_synthesis() {
    let dates = [
        (2020, THESIS_DATE),
        (2020, CalendarDate::new(2023, 3, 15)),
        (2025, CalendarDate::new(2025, 1, 1)),
        (2025, CalendarDate::new(2029, 12, 31)),
    ];
    for (epoch, date) in dates {
        let got = declination_rad(THESIS_SITE_LAT_DEG, THESIS_SITE_LON_DEG, date)
            .unwrap()
            .to_degrees();
        let dt = wmm_reference::years_since(epoch, date.year, day_of_year(date));
        let want = wmm_reference::declination_deg(
            epoch,
            dt,
            THESIS_SITE_LAT_DEG,
            THESIS_SITE_LON_DEG,
            0.0,
        );
        assert!(
            (got - want).abs() < 0.005,
            "{date}: crate {got:.4} vs reference {want:.4}"
        );
    }
    let d = declination_rad(THESIS_SITE_LAT_DEG, THESIS_SITE_LON_DEG, THESIS_DATE)
        .unwrap()
        .to_degrees();
    assert!(
        (d - 10.02).abs() < 0.01,
        "UNIS declination on {THESIS_DATE}: {d:.4} deg"
    );
}

#[test]
fn dates_outside_the_model_are_typed_errors() {
    let min = CalendarDate::new(2020, 1, 1);
    let max = CalendarDate::new(2029, 12, 31);
    for date in [
        CalendarDate::new(2019, 12, 31),
        CalendarDate::new(2030, 1, 1),
    ] {
        let e = declination_rad(78.0, 15.5, date).unwrap_err();
        assert_eq!(e, DeclinationError::OutsideModelValidity { date, min, max });
    }
    assert_eq!(
        declination_rad(78.0, 15.5, CalendarDate::new(2010, 6, 1))
            .unwrap_err()
            .to_string(),
        "declination date 2010-06-01: outside the World Magnetic Model's validity (2020-01-01 to \
         2029-12-31); choose a scenario date in that range"
    );
    assert!(declination_rad(78.0, 15.5, min).is_ok() && declination_rad(78.0, 15.5, max).is_ok());
    let feb30 = CalendarDate::new(2021, 2, 30);
    assert_eq!(
        declination_rad(78.0, 15.5, feb30).unwrap_err(),
        DeclinationError::InvalidDate { date: feb30 }
    );
    let m13 = CalendarDate::new(2021, 13, 1);
    assert_eq!(
        declination_rad(78.0, 15.5, m13).unwrap_err(),
        DeclinationError::InvalidDate { date: m13 }
    );
    assert_eq!(
        declination_rad(91.0, 15.5, THESIS_DATE).unwrap_err(),
        DeclinationError::InvalidLatitude { lat_deg: 91.0 }
    );
    assert_eq!(
        declination_rad(78.0, 181.0, THESIS_DATE).unwrap_err(),
        DeclinationError::InvalidLongitude { lon_deg: 181.0 }
    );
}
