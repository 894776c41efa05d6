// Randomness as docs/model.md §8: every draw of a trial comes from a stream seeded by a
// value derived with SplitMix64 from (experiment seed, cell, trial) and the stream's id.
// The generators and distributions are written out here (not <random>'s distributions,
// whose algorithms differ between standard libraries) so results are bit-identical
// everywhere.
#pragma once

#include <cmath>
#include <cstdint>

namespace herdlab {

// SplitMix64 finaliser (Steele, Lea, Flood 2014): a bijective 64-bit mixer.
constexpr std::uint64_t splitmix64(std::uint64_t x) {
  x += 0x9E3779B97F4A7C15ULL;
  x = (x ^ (x >> 30)) * 0xBF58476D1CE4E5B9ULL;
  x = (x ^ (x >> 27)) * 0x94D049BB133111EBULL;
  return x ^ (x >> 31);
}

// Fold a sequence of integers into one seed; order matters.
constexpr std::uint64_t deriveSeed(std::uint64_t a, std::uint64_t b) {
  return splitmix64(splitmix64(a) ^ (b + 0x632BE59BD9B4E019ULL));
}
constexpr std::uint64_t deriveSeed(std::uint64_t a, std::uint64_t b, std::uint64_t c) {
  return deriveSeed(deriveSeed(a, b), c);
}

// The seed of trial `trial` of cell `cell` of an experiment seeded `seed`.
constexpr std::uint64_t trialSeed(std::uint64_t seed, std::uint64_t cell, std::uint64_t trial) {
  return deriveSeed(seed, cell, trial);
}

// The independent streams of one trial.
enum class Stream : std::uint64_t {
  kInitialState = 1,
  kMotorNoise = 2,
  kElementNoise = 3,
  kSensorNoise = 4,
};

// xoshiro256** 1.0 (Blackman, Vigna): small, fast, and its state is four integers.
class Rng {
 public:
  Rng() : Rng(0) {}
  explicit Rng(std::uint64_t seed) {
    std::uint64_t x = seed;
    for (auto& w : s_) {
      x += 0x9E3779B97F4A7C15ULL;
      std::uint64_t z = x;
      z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ULL;
      z = (z ^ (z >> 27)) * 0x94D049BB133111EBULL;
      w = z ^ (z >> 31);
    }
  }
  static Rng forStream(std::uint64_t trial_seed, Stream stream) {
    return Rng(deriveSeed(trial_seed, static_cast<std::uint64_t>(stream)));
  }

  std::uint64_t next() {
    const std::uint64_t result = rotl(s_[1] * 5, 7) * 9;
    const std::uint64_t t = s_[1] << 17;
    s_[2] ^= s_[0];
    s_[3] ^= s_[1];
    s_[1] ^= s_[2];
    s_[0] ^= s_[3];
    s_[2] ^= t;
    s_[3] = rotl(s_[3], 45);
    return result;
  }
  // uniform in [0, 1) with 53 random bits
  double uniform() { return static_cast<double>(next() >> 11) * 0x1.0p-53; }
  double uniform(double lo, double hi) { return lo + (hi - lo) * uniform(); }
  bool bernoulli(double p) { return uniform() < p; }
  // standard normal, Box-Muller with the second value cached
  double normal() {
    if (has_spare_) {
      has_spare_ = false;
      return spare_;
    }
    double u1 = uniform();
    const double u2 = uniform();
    if (u1 <= 0.0) u1 = 0x1.0p-53;
    const double rad = std::sqrt(-2.0 * std::log(u1));
    const double ang = 6.283185307179586 * u2;
    spare_ = rad * std::sin(ang);
    has_spare_ = true;
    return rad * std::cos(ang);
  }

  // the whole state, for serialisation (CMA-ES checkpoints)
  struct State {
    std::uint64_t s[4];
    bool has_spare;
    double spare;
  };
  State state() const { return State{{s_[0], s_[1], s_[2], s_[3]}, has_spare_, spare_}; }
  void setState(const State& st) {
    for (int i = 0; i < 4; ++i) s_[i] = st.s[i];
    has_spare_ = st.has_spare;
    spare_ = st.spare;
  }

 private:
  static std::uint64_t rotl(std::uint64_t x, int k) { return (x << k) | (x >> (64 - k)); }
  std::uint64_t s_[4];
  bool has_spare_ = false;
  double spare_ = 0.0;
};

}  // namespace herdlab
