// The network's loss draws: numpy's default generator (numpy.random.default_rng(seed): SeedSequence
// hashing the seed into a PCG64 state, `random()` the top 53 bits of each 64-bit output), written out
// so that the core draws numpy's numbers without numpy (the native network FMU has no numpy). The
// algorithms are numpy's documented ones (numpy/random/bit_generator.pyx's SeedSequence,
// numpy/random/src/pcg64: O'Neill's PCG XSL-RR 128/64); tests/test_native_fmus.py holds the draws to
// numpy's own for many seeds, bit for bit.
#pragma once

#include <cstdint>
#include <vector>

namespace cosim
{
  class Pcg64
  {
  public:
    /// The generator numpy.random.default_rng(seed) makes, for a seed >= 0 below 2^64.
    explicit Pcg64(std::uint64_t seed)
    {
      const std::vector<std::uint32_t> pool = seed_pool(seed);
      const std::vector<std::uint64_t> s = generate_state(pool, 4);
      const u128 initstate = ((u128)s[0] << 64) | s[1], initseq = ((u128)s[2] << 64) | s[3];
      state_ = 0, inc_ = (initseq << 1u) | 1u;
      step();
      state_ += initstate;
      step();
    }

    std::uint64_t next64()
    {
      step();
      const std::uint64_t x = (std::uint64_t)(state_ >> 64u) ^ (std::uint64_t)state_;
      const unsigned rot = (unsigned)(state_ >> 122u);
      return (x >> rot) | (x << ((64u - rot) & 63u));
    }

    /// Generator.random(): a double in [0, 1).
    double random() { return (double)(next64() >> 11) * (1.0 / 9007199254740992.0); }

  private:
    using u128 = unsigned __int128;
    static constexpr std::uint32_t INIT_A = 0x43b0d7e5, MULT_A = 0x931e8875, INIT_B = 0x8b51f9dd, MULT_B = 0x58f38ded;
    static constexpr std::uint32_t MIX_MULT_L = 0xca01f9dd, MIX_MULT_R = 0x4973f715;
    static constexpr int XSHIFT = 16, POOL = 4;

    void step()
    {
      static const u128 MULT = ((u128)2549297995355413924ULL << 64) | 4865540595714422341ULL;
      state_ = state_ * MULT + inc_;
    }

    static std::uint32_t hashmix(std::uint32_t value, std::uint32_t & hash_const)
    {
      value ^= hash_const;
      hash_const *= MULT_A;
      value *= hash_const;
      value ^= value >> XSHIFT;
      return value;
    }

    static std::uint32_t mix(std::uint32_t x, std::uint32_t y)
    {
      std::uint32_t r = MIX_MULT_L * x - MIX_MULT_R * y;
      r ^= r >> XSHIFT;
      return r;
    }

    /// SeedSequence(seed).pool: the seed's 32-bit words (least significant first; 0 is one word)
    /// mixed into 4 words.
    static std::vector<std::uint32_t> seed_pool(std::uint64_t seed)
    {
      std::vector<std::uint32_t> entropy;
      do
        entropy.push_back((std::uint32_t)(seed & 0xffffffffu)), seed >>= 32;
      while (seed > 0);
      std::vector<std::uint32_t> mixer(POOL);
      std::uint32_t hash_const = INIT_A;
      for (int i = 0; i < POOL; ++i)
        mixer[i] = hashmix(i < (int)entropy.size() ? entropy[i] : 0u, hash_const);
      for (int src = 0; src < POOL; ++src)
        for (int dst = 0; dst < POOL; ++dst)
          if (src != dst)
            mixer[dst] = mix(mixer[dst], hashmix(mixer[src], hash_const));
      for (std::size_t src = POOL; src < entropy.size(); ++src)
        for (int dst = 0; dst < POOL; ++dst)
          mixer[dst] = mix(mixer[dst], hashmix(entropy[src], hash_const));
      return mixer;
    }

    /// SeedSequence.generate_state(n, uint64): 2n 32-bit words from the pool, paired little-endian.
    static std::vector<std::uint64_t> generate_state(const std::vector<std::uint32_t> & pool, int n)
    {
      std::uint32_t hash_const = INIT_B;
      std::vector<std::uint32_t> words(2 * n);
      for (int i = 0; i < 2 * n; ++i)
      {
        std::uint32_t v = pool[i % POOL];
        v ^= hash_const;
        hash_const *= MULT_B;
        v *= hash_const;
        v ^= v >> XSHIFT;
        words[i] = v;
      }
      std::vector<std::uint64_t> out(n);
      for (int i = 0; i < n; ++i)
        out[i] = (std::uint64_t)words[2 * i] | ((std::uint64_t)words[2 * i + 1] << 32);
      return out;
    }

    u128 state_ = 0, inc_ = 0;
  };
} // namespace cosim
