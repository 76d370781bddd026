//! The instruction set a structure's queries run with, chosen at run time.
//!
//! A release build targets the baseline of its architecture (SSE2 on x86-64), so code
//! that should use AVX2 or AVX-512 where the CPU has them must be compiled for those
//! features separately and picked when it runs. pulp does both without `unsafe` here:
//! its tokens exist only once the CPU is known to have the features, and
//! [`Simd::run`] runs a [`Job`] inside a function compiled with them, so the job's
//! inlined body (the whole walk of a query) is vectorised for the wider registers.
//!
//! Floating-point results do not depend on the instruction set: Rust never contracts a
//! multiply and an add into a fused one, so each lane performs the same IEEE operations
//! whichever registers hold it (tested: every form agrees with naive under every set).

/// An instruction set a query can run with.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Isa {
    /// x86-64-v4: AVX-512 F/BW/CD/DQ/VL with AVX2, FMA and BMI.
    Avx512,
    /// x86-64-v3: AVX2, FMA, BMI.
    Avx2,
    /// What the binary was compiled for, with nothing chosen at run time.
    Baseline,
}

impl Isa {
    /// Every set, widest first.
    pub const ALL: [Isa; 3] = [Isa::Avx512, Isa::Avx2, Isa::Baseline];

    /// The name in parameters, CSV rows and run.json; the baseline is named after the
    /// target's own vector extension.
    pub const fn name(self) -> &'static str {
        match self {
            Isa::Avx512 => "avx512",
            Isa::Avx2 => "avx2",
            Isa::Baseline => {
                if cfg!(target_arch = "x86_64") {
                    "sse2"
                } else if cfg!(target_arch = "aarch64") {
                    "neon"
                } else {
                    "scalar"
                }
            }
        }
    }

    /// The widest set this CPU has.
    pub fn widest() -> Isa {
        Isa::ALL
            .into_iter()
            .find(|&isa| Simd::new(isa).is_some())
            .unwrap_or(Isa::Baseline)
    }

    /// The set `isa=auto` picks: AVX2 where the CPU has it, else the baseline. Not
    /// AVX-512 even where it is there: in `raylab bench --accel
    /// bvh:isa=avx512,bvh:isa=avx2,bvh:isa=sse2` (and the same at `width=8`) on the
    /// teapot and the 100k soup, primary, random and shadow rays, the AVX-512 build of
    /// the 4-wide walk was the slowest of the three in every case, and of the 8-wide walk
    /// in most; its code assembles the lane masks bit by bit in mask registers. A run
    /// can still ask for it by name.
    pub fn auto() -> Isa {
        if Simd::new(Isa::Avx2).is_some() {
            Isa::Avx2
        } else {
            Isa::Baseline
        }
    }

    /// The sets this CPU has, widest first.
    pub fn available() -> Vec<Isa> {
        Isa::ALL
            .into_iter()
            .filter(|&isa| Simd::new(isa).is_some())
            .collect()
    }
}

/// Proof that this CPU has an [`Isa`]'s features, and the means to use them.
#[derive(Clone, Copy, Debug)]
pub struct Simd(Token);

#[derive(Clone, Copy, Debug)]
enum Token {
    #[cfg(target_arch = "x86_64")]
    V4(pulp::x86::V4),
    #[cfg(target_arch = "x86_64")]
    V3(pulp::x86::V3),
    Baseline,
}

impl Simd {
    /// The token for `isa`, or `None` when this CPU lacks it.
    pub fn new(isa: Isa) -> Option<Simd> {
        let token = match isa {
            #[cfg(target_arch = "x86_64")]
            Isa::Avx512 => Token::V4(pulp::x86::V4::try_new()?),
            #[cfg(target_arch = "x86_64")]
            Isa::Avx2 => Token::V3(pulp::x86::V3::try_new()?),
            #[cfg(not(target_arch = "x86_64"))]
            Isa::Avx512 | Isa::Avx2 => return None,
            Isa::Baseline => Token::Baseline,
        };
        Some(Simd(token))
    }

    /// The token of [`Isa::auto`].
    pub fn auto() -> Simd {
        Simd::new(Isa::auto()).expect("the automatic set is available")
    }

    pub fn isa(self) -> Isa {
        match self.0 {
            #[cfg(target_arch = "x86_64")]
            Token::V4(_) => Isa::Avx512,
            #[cfg(target_arch = "x86_64")]
            Token::V3(_) => Isa::Avx2,
            Token::Baseline => Isa::Baseline,
        }
    }

    /// Runs `job` compiled for this set.
    #[inline(always)]
    pub fn run<J: Job>(self, job: J) -> J::Output {
        match self.0 {
            #[cfg(target_arch = "x86_64")]
            Token::V4(v4) => v4.vectorize(Inlined(job)),
            #[cfg(target_arch = "x86_64")]
            Token::V3(v3) => v3.vectorize(Inlined(job)),
            Token::Baseline => job.run(),
        }
    }
}

/// Work to run under an instruction set. Its `run`, and everything `run` calls that
/// should use the set, must be `#[inline(always)]`: a call that is not inlined runs its
/// baseline code. (A closure cannot be so marked on stable Rust, and the compiler does
/// not inline a large one into pulp's target-feature function, so a job is a type.)
pub trait Job {
    type Output;
    fn run(self) -> Self::Output;
}

/// A [`Job`] as pulp's nullary function.
struct Inlined<J>(J);

impl<J: Job> pulp::NullaryFnOnce for Inlined<J> {
    type Output = J::Output;

    #[inline(always)]
    fn call(self) -> J::Output {
        self.0.run()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    struct Sum(u32, u32);

    impl Job for Sum {
        type Output = u32;
        fn run(self) -> u32 {
            self.0 + self.1
        }
    }

    #[test]
    fn the_baseline_is_always_there_and_sets_are_listed_widest_first() {
        let available = Isa::available();
        assert_eq!(available.last(), Some(&Isa::Baseline));
        assert_eq!(available[0], Isa::widest());
        assert!(available.contains(&Isa::auto()));
        assert_ne!(Isa::auto(), Isa::Avx512);
        for isa in available {
            assert_eq!(Simd::new(isa).unwrap().isa(), isa);
            assert_eq!(Simd::new(isa).unwrap().run(Sum(2, 3)), 5);
        }
        // x86-64-v4 implies v3 on every CPU that has it.
        if Simd::new(Isa::Avx512).is_some() {
            assert!(Simd::new(Isa::Avx2).is_some());
        }
    }
}
