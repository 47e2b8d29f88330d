// Digests of wire messages: a 64-bit FNV-1a over every field's bits, in
// field order (doubles by their bit patterns, so -0.0 and 0.0 differ, as
// they would in the factors built from them). Replicas chain the digests of
// the batches they fused (digest_chain): equal chains, equal factor sets.
// Not cryptographic: it detects divergence, it does not authenticate.
#pragma once

#include <cstdint>

#include "msg/messages.hpp"

namespace cobsp::msg {

inline constexpr std::uint64_t kDigestSeed = 0xcbf29ce484222325ull;  // FNV-1a offset basis

std::uint64_t digest(const MeasurementBatch& batch);
// The chain after fusing a batch with `batch_digest` on top of `chain`.
std::uint64_t digest_chain(std::uint64_t chain, std::uint64_t batch_digest);

}  // namespace cobsp::msg
