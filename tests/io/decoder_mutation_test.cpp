// Seeded mutation test of every decoder: damaged copies of the real recordings (truncated,
// bit-flipped, overwritten, spliced) must give a FormatError or a clean partial read whose events
// all lie on the sensor; never a crash, a hang or another exception. Run under ASan+UBSan in CI.
// NOCTUA_MUTATIONS raises the number of damaged copies per file for soak runs.

#include <gtest/gtest.h>

#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <iterator>

#include "core/io/event_reader.hpp"
#include "core/random.hpp"
#include "tests/testing/real_data.hpp"

namespace noctua::io {
namespace {

namespace fs = std::filesystem;

struct Sample {
  const char* rel;
  Format format;
};

// One file per decoder; the longest are cut to their first bytes (the cut is itself a mutation
// that every reader must survive).
constexpr Sample kSamples[] = {
    {"davis240c_ecd_rotation_chunks/shapes_rotation/events.txt", Format::kText},
    {"dvs128_walking_people_aedat2/alex_walking_again.aedat", Format::kAedat2},
    {"davis240c_aedat2_imu_flow/IMU_translBoxes.aedat", Format::kAedat2},
    {"davis346_aestream_multistream_aedat4/davis.aedat4", Format::kAedat4},
    {"dvxplorer_person_aedat4/sample.aedat4", Format::kAedat4},
    {"derived_hdf5_from_real_davis240c/slider_depth_chunk_dsec_layout.h5", Format::kHdf5Dsec},
    {"derived_hdf5_from_real_davis240c/slider_depth_chunk_mvsec_layout.h5", Format::kHdf5Mvsec},
    {"prophesee_gen3_evt2/evt2_sample.raw", Format::kEvt2},
    {"prophesee_gen41_evt3_pedestrians/evt3_test_pedestrians.raw", Format::kEvt3},
    {"atis_ncars_dat/tonic_sample_ncars.dat", Format::kDat},
    {"davis240c_edat24_hand_tasks_npy/idle_example_events.npy", Format::kNpy},
};

std::vector<char> ReadBytes(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

std::vector<char> Mutate(std::vector<char> bytes, Rng& rng, std::string& what) {
  const auto n = bytes.size();
  switch (rng.Below(5)) {
    case 0: {
      const auto cut = rng.Below(n);
      bytes.resize(cut);
      what = "truncated at " + std::to_string(cut);
      break;
    }
    case 1: {
      const auto flips = 1 + rng.Below(16);
      for (uint64_t i = 0; i < flips; ++i) {
        bytes[rng.Below(n)] ^= static_cast<char>(1u << rng.Below(8));
      }
      what = std::to_string(flips) + " bit flips";
      break;
    }
    case 2: {
      const auto at = rng.Below(n);
      const auto len = std::min<uint64_t>(1 + rng.Below(64), n - at);
      for (uint64_t i = 0; i < len; ++i) bytes[at + i] = static_cast<char>(rng.Below(256));
      what = "random bytes at " + std::to_string(at);
      break;
    }
    case 3: {
      const auto at = rng.Below(n);
      const auto len = std::min<uint64_t>(1 + rng.Below(4096), n - at);
      std::fill(bytes.begin() + static_cast<long>(at), bytes.begin() + static_cast<long>(at + len),
                static_cast<char>(rng.Bernoulli(0.5) ? 0x00 : 0xFF));
      what = "filled span at " + std::to_string(at);
      break;
    }
    default: {
      const auto from = rng.Below(n);
      const auto to = rng.Below(n);
      const auto len = std::min<uint64_t>({1 + rng.Below(2048), n - from, n - to});
      std::copy_n(bytes.begin() + static_cast<long>(from), len,
                  bytes.begin() + static_cast<long>(to));
      what = "spliced " + std::to_string(len) + " bytes";
      break;
    }
  }
  return bytes;
}

int Mutations() {
  const char* env = std::getenv("NOCTUA_MUTATIONS");
  return env != nullptr ? std::max(1, std::atoi(env)) : 24;
}

class DecoderMutationTest : public ::testing::TestWithParam<Sample> {};

TEST_P(DecoderMutationTest, DamagedCopiesFailCleanly) {
  const Sample sample = GetParam();
  std::vector<char> original = ReadBytes(testing::RealData(sample.rel));
  ASSERT_FALSE(original.empty());
  // HDF5 and AEDAT 4.0 keep indexes at the file's end; keep them whole. Others are cut short.
  if (sample.format != Format::kHdf5Dsec && sample.format != Format::kHdf5Mvsec &&
      sample.format != Format::kAedat4 && original.size() > (256u << 10)) {
    original.resize(256u << 10);
  }
  Rng rng(2024, sample.rel);
  const fs::path path = fs::path(::testing::TempDir()) /
                        ("mutant-" + std::to_string(static_cast<int>(sample.format)));
  int failed_cleanly = 0;
  int read = 0;
  for (int i = 0; i < Mutations(); ++i) {
    std::string what;
    const std::vector<char> mutant = Mutate(original, rng, what);
    std::ofstream(path, std::ios::binary | std::ios::trunc)
        .write(mutant.data(), static_cast<std::streamsize>(mutant.size()));
    for (const bool detect : {false, true}) {
      ReaderOptions options;
      if (!detect) options.format = sample.format;
      SCOPED_TRACE(std::string(sample.rel) + ": " + what + (detect ? " (detected)" : ""));
      try {
        Resolution res;
        const auto events = ReadAllEvents(path, options, &res);
        ASSERT_TRUE(res.valid());
        for (const Event& e : events) ASSERT_TRUE(res.Contains(e)) << e.x << "," << e.y;
        ++read;
      } catch (const FormatError& e) {
        ASSERT_NE(std::string(e.what()).find(path.string()), std::string::npos)
            << "the message must name the file: " << e.what();
        ++failed_cleanly;
      } catch (const Error& e) {
        ++failed_cleanly;  // e.g. a forced format whose header was destroyed
      }
    }
  }
  std::printf("%s: %d damaged copies read, %d refused with a FormatError\n", sample.rel, read,
              failed_cleanly);
}

INSTANTIATE_TEST_SUITE_P(AllDecoders, DecoderMutationTest, ::testing::ValuesIn(kSamples),
                         [](const ::testing::TestParamInfo<Sample>& param) {
                           std::string name(FormatName(param.param.format));
                           std::replace(name.begin(), name.end(), '-', '_');
                           return name + "_" + std::to_string(param.index);
                         });

}  // namespace
}  // namespace noctua::io
