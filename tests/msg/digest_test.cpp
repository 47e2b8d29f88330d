// A MeasurementBatch as bytes (the journal's records, the digests): exact
// both ways, and bytes that end early, run on or break a bound refused.
#include "msg/digest.hpp"

#include <gtest/gtest.h>

#include "msg/limits.hpp"
#include "sample_messages.hpp"

namespace cobsp::msg {
namespace {

using testing::SampleSize;

TEST(BatchBytes, RoundTripExactlyAtEverySize) {
  for (SampleSize size : {SampleSize::kEmpty, SampleSize::kTypical, SampleSize::kMaximal}) {
    for (std::uint64_t seq : {0u, 3u}) {
      const MeasurementBatch b = testing::make_batch(2, seq, size);
      auto back = decode(encode(b));
      ASSERT_TRUE(back) << back.status().to_string();
      EXPECT_TRUE(*back == b);
      EXPECT_EQ(digest(*back), digest(b));
    }
  }
}

TEST(BatchBytes, DigestSeesEveryBit) {
  const MeasurementBatch b = testing::make_batch(2, 3, SampleSize::kTypical);
  MeasurementBatch c = b;
  c.imu.covariance(14, 14) = std::nextafter(c.imu.covariance(14, 14), 1e9);
  EXPECT_NE(digest(b), digest(c));
  c = b;
  c.incarnation += 1;
  EXPECT_NE(digest(b), digest(c));
  EXPECT_NE(digest_chain(kDigestSeed, digest(b)), digest_chain(kDigestSeed, digest(c)));
}

TEST(BatchBytes, MalformedBytesAreRefused) {
  const std::string bytes = encode(testing::make_batch(2, 3, SampleSize::kTypical));
  EXPECT_FALSE(decode(std::string_view(bytes).substr(0, bytes.size() - 1)));
  EXPECT_FALSE(decode(bytes + "x"));
  EXPECT_FALSE(decode(""));
  // A sequence length over its bound (the raw IMU count follows the fixed
  // fields) is refused before anything is allocated.
  MeasurementBatch b = testing::make_batch(2, 3, SampleSize::kEmpty);
  std::string e = encode(b);
  const std::size_t raw_count_at = e.size() - 3 * sizeof(std::uint64_t);
  const std::uint64_t huge = kMaxImuSamples + 1;
  std::memcpy(e.data() + raw_count_at, &huge, sizeof huge);
  auto refused = decode(e);
  ASSERT_FALSE(refused);
  EXPECT_NE(refused.status().message().find("over a bound"), std::string::npos);
}

}  // namespace
}  // namespace cobsp::msg
