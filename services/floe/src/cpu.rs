//! The CPU check at start: the build is for x86-64-v3 (`.cargo/config.toml`), and a CPU
//! without one of its instruction sets would stop with SIGILL somewhere in the physics. `main`
//! asks [`missing_features`] first and exits with a message that names what is missing.
//!
//! std's `is_x86_feature_detected!` cannot tell: for a feature the build was compiled with it
//! answers `true` without asking the CPU. This reads CPUID (and XCR0, whether the OS saves the
//! AVX registers) itself.

/// The CPUID and XCR0 words the x86-64-v3 features are read from.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct CpuWords {
    /// Leaf 1, ECX: FMA (12), MOVBE (22), OSXSAVE (27), AVX (28), F16C (29).
    pub leaf1_ecx: u32,
    /// Leaf 7 sub-leaf 0, EBX: BMI1 (3), AVX2 (5), BMI2 (8).
    pub leaf7_ebx: u32,
    /// Leaf 0x8000_0001, ECX: LZCNT (5).
    pub ext1_ecx: u32,
    /// XCR0 (0 when OSXSAVE is clear): the OS saves SSE (bit 1) and AVX (bit 2) state.
    pub xcr0: u64,
}

/// A feature: its name, whether this build was compiled for it, and whether a CPU has it.
type Feature = (&'static str, bool, fn(&CpuWords) -> bool);

/// Each feature of x86-64-v3, with where CPUID reports it.
const FEATURES: [Feature; 8] = [
    ("avx", cfg!(target_feature = "avx"), |w| {
        bit(w.leaf1_ecx, 28) && os_saves_avx(w)
    }),
    ("avx2", cfg!(target_feature = "avx2"), |w| {
        bit(w.leaf7_ebx, 5) && os_saves_avx(w)
    }),
    ("fma", cfg!(target_feature = "fma"), |w| {
        bit(w.leaf1_ecx, 12) && os_saves_avx(w)
    }),
    ("f16c", cfg!(target_feature = "f16c"), |w| {
        bit(w.leaf1_ecx, 29)
    }),
    ("movbe", cfg!(target_feature = "movbe"), |w| {
        bit(w.leaf1_ecx, 22)
    }),
    ("bmi1", cfg!(target_feature = "bmi1"), |w| {
        bit(w.leaf7_ebx, 3)
    }),
    ("bmi2", cfg!(target_feature = "bmi2"), |w| {
        bit(w.leaf7_ebx, 8)
    }),
    ("lzcnt", cfg!(target_feature = "lzcnt"), |w| {
        bit(w.ext1_ecx, 5)
    }),
];

/// The OS has enabled XSAVE (OSXSAVE) and saves the SSE and AVX registers (XCR0 bits 1, 2):
/// without it no AVX instruction, AVX2 and FMA included, may run.
fn os_saves_avx(w: &CpuWords) -> bool {
    bit(w.leaf1_ecx, 27) && w.xcr0 & 0b110 == 0b110
}

fn bit(word: u32, i: u32) -> bool {
    word >> i & 1 == 1
}

/// The features this build needs that `w` does not report, in [`FEATURES`] order.
pub fn missing_in(w: &CpuWords) -> Vec<&'static str> {
    FEATURES
        .iter()
        .filter(|(_, compiled, has)| *compiled && !has(w))
        .map(|(name, _, _)| *name)
        .collect()
}

/// This CPU's words.
#[cfg(target_arch = "x86_64")]
#[allow(unused_unsafe)]
pub fn this_cpu() -> CpuWords {
    use std::arch::x86_64::{__cpuid, __cpuid_count};
    // SAFETY: CPUID exists on every x86-64 CPU; the leaves are checked against the highest
    // basic and extended leaf before they are read.
    let max = unsafe { __cpuid(0) }.eax;
    let max_ext = unsafe { __cpuid(0x8000_0000) }.eax;
    let leaf1_ecx = unsafe { __cpuid(1) }.ecx;
    let leaf7_ebx = if max >= 7 {
        unsafe { __cpuid_count(7, 0) }.ebx
    } else {
        0
    };
    let ext1_ecx = if max_ext >= 0x8000_0001 {
        unsafe { __cpuid(0x8000_0001) }.ecx
    } else {
        0
    };
    let xcr0 = if bit(leaf1_ecx, 27) { xgetbv0() } else { 0 };
    CpuWords {
        leaf1_ecx,
        leaf7_ebx,
        ext1_ecx,
        xcr0,
    }
}

/// XCR0, by XGETBV (only called when CPUID's OSXSAVE says the instruction is enabled).
#[cfg(target_arch = "x86_64")]
fn xgetbv0() -> u64 {
    let (lo, hi): (u32, u32);
    // SAFETY: OSXSAVE is set, so XGETBV is enabled; it reads XCR0 into EDX:EAX and touches
    // nothing else.
    unsafe {
        std::arch::asm!("xgetbv", in("ecx") 0u32, out("eax") lo, out("edx") hi,
            options(nomem, nostack, preserves_flags));
    }
    u64::from(hi) << 32 | u64::from(lo)
}

/// The features this build needs that this CPU lacks (none off x86-64, where the build has
/// no such flags).
pub fn missing_features() -> Vec<&'static str> {
    #[cfg(target_arch = "x86_64")]
    {
        missing_in(&this_cpu())
    }
    #[cfg(not(target_arch = "x86_64"))]
    {
        Vec::new()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A CPU that reports nothing lacks every feature the build was compiled for; one that
    /// reports everything lacks none.
    #[test]
    fn features_are_read_from_their_cpuid_bits() {
        let none = CpuWords {
            leaf1_ecx: 0,
            leaf7_ebx: 0,
            ext1_ecx: 0,
            xcr0: 0,
        };
        let compiled: Vec<&str> = FEATURES.iter().filter(|f| f.1).map(|f| f.0).collect();
        assert_eq!(missing_in(&none), compiled);
        let all = CpuWords {
            leaf1_ecx: 1 << 12 | 1 << 22 | 1 << 27 | 1 << 28 | 1 << 29,
            leaf7_ebx: 1 << 3 | 1 << 5 | 1 << 8,
            ext1_ecx: 1 << 5,
            xcr0: 0b111,
        };
        assert!(missing_in(&all).is_empty());
        // AVX reported by CPUID but its registers not saved by the OS: no AVX, AVX2 or FMA.
        let no_os = CpuWords { xcr0: 0b011, ..all };
        let lost: Vec<&str> = ["avx", "avx2", "fma"]
            .into_iter()
            .filter(|n| compiled.contains(n))
            .collect();
        assert_eq!(missing_in(&no_os), lost);
        // One bit cleared: exactly that feature.
        let no_bmi2 = CpuWords {
            leaf7_ebx: all.leaf7_ebx & !(1 << 8),
            ..all
        };
        let want: Vec<&str> = compiled.iter().copied().filter(|n| *n == "bmi2").collect();
        assert_eq!(missing_in(&no_bmi2), want);
    }

    /// The build is for x86-64-v3 (.cargo/config.toml), and the machine that runs the tests
    /// can run it (else nothing here would have started).
    #[test]
    #[cfg(target_arch = "x86_64")]
    fn this_cpu_has_what_this_build_needs() {
        assert_eq!(missing_features(), Vec::<&str>::new());
    }
}
