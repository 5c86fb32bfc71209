//! A small, fast, deterministic random number generator (xoshiro256++), one per env.

/// xoshiro256++ seeded through SplitMix64. Each env owns one, seeded by `(seed, env id)`,
/// so results do not depend on how envs are spread over threads.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Rng {
    s: [u64; 4],
}

fn splitmix(x: &mut u64) -> u64 {
    *x = x.wrapping_add(0x9E37_79B9_7F4A_7C15);
    let mut z = *x;
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

impl Rng {
    /// Generator for env `stream` of run `seed`.
    ///
    /// ```
    /// let mut a = slung_tasks::Rng::new(1, 7);
    /// let mut b = slung_tasks::Rng::new(1, 7);
    /// assert_eq!(a.next_u64(), b.next_u64());
    /// assert_ne!(slung_tasks::Rng::new(1, 8).next_u64(), slung_tasks::Rng::new(1, 7).next_u64());
    /// ```
    pub fn new(seed: u64, stream: u64) -> Self {
        let mut x = seed ^ splitmix(&mut stream.wrapping_mul(0xD1B5_4A32_D192_ED03).clone());
        let mut s = [0u64; 4];
        for v in &mut s {
            *v = splitmix(&mut x);
        }
        if s == [0; 4] {
            s[0] = 1;
        }
        Self { s }
    }

    /// Next 64 random bits.
    pub fn next_u64(&mut self) -> u64 {
        let result = self.s[0]
            .wrapping_add(self.s[3])
            .rotate_left(23)
            .wrapping_add(self.s[0]);
        let t = self.s[1] << 17;
        self.s[2] ^= self.s[0];
        self.s[3] ^= self.s[1];
        self.s[1] ^= self.s[2];
        self.s[0] ^= self.s[3];
        self.s[2] ^= t;
        self.s[3] = self.s[3].rotate_left(45);
        result
    }

    /// Uniform in `[0, 1)`.
    pub fn unit(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
    }

    /// Uniform in `[lo, hi)`.
    pub fn uniform(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * self.unit()
    }

    /// Uniform integer in `[0, n)`; `n` must be > 0.
    pub fn below(&mut self, n: usize) -> usize {
        (((self.next_u64() >> 32) * n as u64) >> 32) as usize
    }

    /// Uniform point in the ball of radius `r`.
    pub fn in_ball(&mut self, r: f64) -> glam::DVec3 {
        loop {
            let v = glam::DVec3::new(
                self.uniform(-1.0, 1.0),
                self.uniform(-1.0, 1.0),
                self.uniform(-1.0, 1.0),
            );
            if v.length_squared() <= 1.0 {
                return v * r;
            }
        }
    }

    /// Uniform unit vector.
    pub fn on_sphere(&mut self) -> glam::DVec3 {
        loop {
            let v = self.in_ball(1.0);
            let l = v.length();
            if l > 1e-3 {
                return v / l;
            }
        }
    }
}
