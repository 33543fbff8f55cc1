//! Which x86-64 vector level the kernels run at (detected once, or forced by `C2F_SIMD`), the
//! `multiversioned!` dispatch of element-wise kernels, and the vector types the gemm
//! microkernel is written against.
//!
//! Every kernel gives the same bits at every level: element-wise kernels do the same IEEE
//! operation per element whatever the vector width, and the gemm ([`super::gemm`]) reduces in an
//! order that does not depend on the width (one fused multiply-add chain per output element).
//! So forcing a level (`C2F_SIMD=scalar|avx2|avx512`) changes only the speed; the determinism
//! tests (`tests/determinism.rs`) use it to prove that.

use std::sync::atomic::{AtomicU8, Ordering};

/// A vector level of the kernels.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
pub enum Level {
    /// Baseline x86-64 (or another architecture): scalar code, `f32::mul_add` for FMA.
    Scalar = 1,
    /// AVX2 + FMA (x86-64-v3): 8 lanes.
    Avx2 = 3,
    /// AVX-512 F/BW/VL/DQ (x86-64-v4): 16 lanes.
    Avx512 = 4,
}

impl Level {
    /// Its name as `C2F_SIMD` takes it.
    pub fn name(self) -> &'static str {
        match self {
            Level::Scalar => "scalar",
            Level::Avx2 => "avx2",
            Level::Avx512 => "avx512",
        }
    }

    /// Parses a `C2F_SIMD` value (`auto` is `None`).
    pub fn parse(s: &str) -> std::result::Result<Option<Level>, String> {
        match s.trim().to_ascii_lowercase().as_str() {
            "" | "auto" => Ok(None),
            "scalar" | "none" | "baseline" => Ok(Some(Level::Scalar)),
            "avx2" | "v3" => Ok(Some(Level::Avx2)),
            "avx512" | "avx-512" | "v4" => Ok(Some(Level::Avx512)),
            other => Err(format!("C2F_SIMD={other:?} is not a vector level: use auto, scalar, avx2 or avx512")),
        }
    }

    fn from_u8(v: u8) -> Level {
        match v {
            4 => Level::Avx512,
            3 => Level::Avx2,
            _ => Level::Scalar,
        }
    }
}

/// The best level this CPU supports (detected once).
pub fn detected() -> Level {
    static LEVEL: std::sync::OnceLock<Level> = std::sync::OnceLock::new();
    *LEVEL.get_or_init(|| {
        #[cfg(target_arch = "x86_64")]
        {
            use std::arch::is_x86_feature_detected as has;
            let v3 = has!("avx2") && has!("fma") && has!("bmi1") && has!("bmi2") && has!("lzcnt") && has!("popcnt");
            if v3 && has!("avx512f") && has!("avx512bw") && has!("avx512vl") && has!("avx512dq") {
                return Level::Avx512;
            }
            if v3 {
                return Level::Avx2;
            }
        }
        Level::Scalar
    })
}

/// 0: not decided yet; else the level as u8.
static ACTIVE: AtomicU8 = AtomicU8::new(0);

/// The level the kernels run at: [`detected`], lowered by `C2F_SIMD` (read once) or by
/// [`force`]. A level above what the CPU has is lowered to [`detected`], with a warning.
pub fn level() -> Level {
    let v = ACTIVE.load(Ordering::Relaxed);
    if v != 0 {
        return Level::from_u8(v);
    }
    let want = std::env::var("C2F_SIMD").ok().filter(|s| !s.trim().is_empty());
    let lvl = match want.as_deref().map(Level::parse) {
        None | Some(Ok(None)) => detected(),
        Some(Ok(Some(l))) => clamp(l),
        Some(Err(msg)) => {
            eprintln!("warning: {msg}; using {}", detected().name());
            detected()
        }
    };
    ACTIVE.store(lvl as u8, Ordering::Relaxed);
    lvl
}

fn clamp(l: Level) -> Level {
    if l > detected() {
        eprintln!(
            "warning: C2F_SIMD asks for {} but this CPU has only {}; using {}",
            l.name(),
            detected().name(),
            detected().name()
        );
        detected()
    } else {
        l
    }
}

/// Runs the kernels at `level` from now on (lowered to what the CPU has); `None`: back to
/// [`detected`]. Results do not depend on it, only the speed (what the determinism test proves).
pub fn force(level: Option<Level>) -> Level {
    let l = level.map(clamp).unwrap_or_else(detected);
    ACTIVE.store(l as u8, Ordering::Relaxed);
    l
}

/// Every level this CPU can run, lowest first.
pub fn available() -> Vec<Level> {
    [Level::Scalar, Level::Avx2, Level::Avx512].into_iter().filter(|&l| l <= detected()).collect()
}

/// Defines `fn $name(args)` that runs `$imp(args)` compiled for AVX-512 (x86-64-v4) or
/// AVX2+FMA (v3) at those [`level`]s, else for the baseline target. The crate is built for
/// baseline x86-64 (SSE2), which would leave the element-wise kernels 4 lanes wide; `$imp`
/// must be `#[inline(always)]` so that it is compiled inside each variant, and must not reduce
/// across elements in an order that depends on the vector width.
macro_rules! multiversioned {
    ($(#[$m:meta])* $vis:vis fn $name:ident = $imp:ident($($arg:ident: $t:ty),* $(,)?)) => {
        $(#[$m])*
        $vis fn $name($($arg: $t),*) {
            #[cfg(target_arch = "x86_64")]
            {
                #[target_feature(enable = "avx512f,avx512bw,avx512vl,avx512dq,avx2,fma,bmi1,bmi2,lzcnt,popcnt")]
                #[allow(clippy::too_many_arguments)]
                fn v4($($arg: $t),*) {
                    $imp($($arg),*)
                }
                #[target_feature(enable = "avx2,fma,bmi1,bmi2,lzcnt,popcnt")]
                #[allow(clippy::too_many_arguments)]
                fn v3($($arg: $t),*) {
                    $imp($($arg),*)
                }
                match $crate::learn::kernels::simd::level() {
                    // SAFETY: `level()` never exceeds what the CPU has (checked at detection).
                    $crate::learn::kernels::simd::Level::Avx512 => return unsafe { v4($($arg),*) },
                    // SAFETY: as above.
                    $crate::learn::kernels::simd::Level::Avx2 => return unsafe { v3($($arg),*) },
                    $crate::learn::kernels::simd::Level::Scalar => {}
                }
            }
            $imp($($arg),*)
        }
    };
}
pub(crate) use multiversioned;

/// A vector of `LANES` f32 that the gemm microkernel is generic over. `fmadd` must be the
/// correctly rounded fused multiply-add on every lane, so that every implementation computes
/// the same bits.
pub(crate) trait Vector: Copy {
    const LANES: usize;
    /// # Safety
    /// The CPU has the implementation's features.
    unsafe fn zero() -> Self;
    /// # Safety
    /// As [`Vector::zero`].
    unsafe fn splat(v: f32) -> Self;
    /// # Safety
    /// `p` points at `LANES` readable floats; the CPU has the features.
    unsafe fn load(p: *const f32) -> Self;
    /// # Safety
    /// `p` points at `LANES` writable floats; the CPU has the features.
    unsafe fn store(self, p: *mut f32);
    /// `a · b + c`, one rounding.
    /// # Safety
    /// As [`Vector::zero`].
    unsafe fn fmadd(a: Self, b: Self, c: Self) -> Self;
}

/// One f32 (the baseline): `f32::mul_add`, which is correctly rounded on every target (a
/// libm call where the CPU has no FMA).
#[derive(Clone, Copy)]
pub(crate) struct Scalar(f32);

impl Vector for Scalar {
    const LANES: usize = 1;
    #[inline(always)]
    unsafe fn zero() -> Self {
        Scalar(0.0)
    }
    #[inline(always)]
    unsafe fn splat(v: f32) -> Self {
        Scalar(v)
    }
    #[inline(always)]
    unsafe fn load(p: *const f32) -> Self {
        Scalar(*p)
    }
    #[inline(always)]
    unsafe fn store(self, p: *mut f32) {
        *p = self.0
    }
    #[inline(always)]
    unsafe fn fmadd(a: Self, b: Self, c: Self) -> Self {
        Scalar(a.0.mul_add(b.0, c.0))
    }
}

#[cfg(target_arch = "x86_64")]
pub(crate) use x86::{Avx2, Avx512};

#[cfg(target_arch = "x86_64")]
mod x86 {
    use std::arch::x86_64::*;

    use super::Vector;

    /// 8 lanes of AVX2 + FMA.
    #[derive(Clone, Copy)]
    pub(crate) struct Avx2(__m256);

    impl Vector for Avx2 {
        const LANES: usize = 8;
        #[inline(always)]
        unsafe fn zero() -> Self {
            Avx2(_mm256_setzero_ps())
        }
        #[inline(always)]
        unsafe fn splat(v: f32) -> Self {
            Avx2(_mm256_set1_ps(v))
        }
        #[inline(always)]
        unsafe fn load(p: *const f32) -> Self {
            Avx2(_mm256_loadu_ps(p))
        }
        #[inline(always)]
        unsafe fn store(self, p: *mut f32) {
            _mm256_storeu_ps(p, self.0)
        }
        #[inline(always)]
        unsafe fn fmadd(a: Self, b: Self, c: Self) -> Self {
            Avx2(_mm256_fmadd_ps(a.0, b.0, c.0))
        }
    }

    /// 16 lanes of AVX-512 F.
    #[derive(Clone, Copy)]
    pub(crate) struct Avx512(__m512);

    impl Vector for Avx512 {
        const LANES: usize = 16;
        #[inline(always)]
        unsafe fn zero() -> Self {
            Avx512(_mm512_setzero_ps())
        }
        #[inline(always)]
        unsafe fn splat(v: f32) -> Self {
            Avx512(_mm512_set1_ps(v))
        }
        #[inline(always)]
        unsafe fn load(p: *const f32) -> Self {
            Avx512(_mm512_loadu_ps(p))
        }
        #[inline(always)]
        unsafe fn store(self, p: *mut f32) {
            _mm512_storeu_ps(p, self.0)
        }
        #[inline(always)]
        unsafe fn fmadd(a: Self, b: Self, c: Self) -> Self {
            Avx512(_mm512_fmadd_ps(a.0, b.0, c.0))
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parse_names() {
        assert_eq!(Level::parse("auto"), Ok(None));
        assert_eq!(Level::parse("AVX2"), Ok(Some(Level::Avx2)));
        assert_eq!(Level::parse("avx512"), Ok(Some(Level::Avx512)));
        assert_eq!(Level::parse("scalar"), Ok(Some(Level::Scalar)));
        assert!(Level::parse("sse9").unwrap_err().contains("auto, scalar, avx2 or avx512"));
    }

    #[test]
    fn available_starts_at_scalar_and_ends_at_detected() {
        let a = available();
        assert_eq!(a.first(), Some(&Level::Scalar));
        assert_eq!(a.last(), Some(&detected()));
    }
}
