// A stand-in for libFuzzer's main where only g++ is available: feeds LLVMFuzzerTestOneInput random
// byte strings (no coverage guidance) for a wall-clock budget, then prints the execution count.
// Under -fsanitize=address,undefined -fno-sanitize-recover=all any memory error or undefined
// behaviour aborts the run, as does a contract violation inside the target (a "finding").
//
// Usage: core_fuzz_driver SECONDS [SEED] [CORPUS_FILE...]
//   SECONDS  wall-clock budget, > 0
//   SEED     the random stream's seed (default 1); the same seed gives the same inputs
//   CORPUS_FILE  inputs replayed first (e.g. a crash file to reproduce a finding)
#include <chrono>
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <iterator>
#include <random>
#include <vector>

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size);

int main(int argc, char** argv) {
  if (argc < 2) {
    std::fprintf(stderr, "usage: %s SECONDS [SEED] [CORPUS_FILE...]\n", argv[0]);
    return 2;
  }
  const double seconds = std::atof(argv[1]);
  if (!(seconds > 0)) {
    std::fprintf(stderr, "SECONDS=%s: valid: a number > 0\n", argv[1]);
    return 2;
  }
  const unsigned long long seed = argc > 2 ? std::strtoull(argv[2], nullptr, 10) : 1ull;
  for (int i = 3; i < argc; ++i) {  // replay given inputs first
    std::ifstream f(argv[i], std::ios::binary);
    std::vector<std::uint8_t> bytes((std::istreambuf_iterator<char>(f)), std::istreambuf_iterator<char>());
    LLVMFuzzerTestOneInput(bytes.data(), bytes.size());
  }
  std::mt19937_64 rng(seed);
  std::uniform_int_distribution<int> byte(0, 255);
  std::geometric_distribution<std::size_t> length(1.0 / 600.0);  // mean ~600 bytes
  std::vector<std::uint8_t> buf;
  const auto start = std::chrono::steady_clock::now();
  unsigned long long executions = 0;
  std::size_t bytes_total = 0;
  for (;;) {
    if ((executions & 63u) == 0) {
      const std::chrono::duration<double> el = std::chrono::steady_clock::now() - start;
      if (el.count() >= seconds) break;
    }
    buf.resize(length(rng) % 8192);
    for (auto& v : buf) v = static_cast<std::uint8_t>(byte(rng));
    LLVMFuzzerTestOneInput(buf.data(), buf.size());
    ++executions;
    bytes_total += buf.size();
  }
  const std::chrono::duration<double> el = std::chrono::steady_clock::now() - start;
  std::printf("core_fuzz: %llu executions in %.1f s (seed %llu, mean input %.0f bytes), findings: 0\n",
              executions, el.count(), seed, executions ? double(bytes_total) / double(executions) : 0.0);
  return 0;
}
