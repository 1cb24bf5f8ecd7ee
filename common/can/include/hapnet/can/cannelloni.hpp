#pragma once
/// @file
/// The cannelloni UDP format (version 2), so that hapnet can reach a real bus through a
/// cannelloni gateway, or its own virtual drives where AF_CAN is missing. Big-endian throughout:
///   header: version (2), op code (0 = DATA), sequence number u8, frame count u16
///   frame:  can_id u32 (Linux EFF/RTR/ERR flags), len u8 (| 0x80 for CAN FD, then a flags
///           byte), data (none for RTR frames)

#include <cstddef>
#include <cstdint>

#include "hapnet/can/frame.hpp"
#include "hapnet/can/transport.hpp"

namespace hapnet::can {

inline constexpr std::uint8_t kCannelloniVersion = 2;
inline constexpr std::uint8_t kCannelloniOpData = 0;
inline constexpr std::size_t kCannelloniHeaderSize = 5;
/// Largest UDP payload hapnet writes (fits an Ethernet MTU).
inline constexpr std::size_t kCannelloniMaxPacket = 1400;

/// Encodes @p count frames into @p out (capacity @p capacity). @return bytes written, or 0 if
/// they do not fit or a frame is invalid. Pure, no allocation.
std::size_t EncodeCannelloni(std::uint8_t sequence, const CanFrame* frames, std::size_t count,
                             std::uint8_t* out, std::size_t capacity) noexcept;

/// Why a packet did not decode.
enum class DecodeError : std::uint8_t {
  kOk,
  kTooShort,
  kBadVersion,
  kNotData,
  kTruncatedFrame,
  kBadLength,
  kTrailingBytes,
  kTooManyFrames,
};
const char* DecodeErrorName(DecodeError e) noexcept;

/// Decodes a packet into up to @p max frames. @p count receives the number decoded. Pure.
DecodeError DecodeCannelloni(const std::uint8_t* packet, std::size_t size, CanFrame* frames,
                             std::size_t max, std::size_t& count,
                             std::uint8_t* sequence = nullptr) noexcept;

}  // namespace hapnet::can
