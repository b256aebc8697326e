#pragma once
// The UR Real-Time Data Exchange wire format, protocol version 2 (port
// 30004): packets are a big-endian uint16 size (header included), a uint8
// type and a payload. Shared by the driver and the emulator; every parse is
// bounds-checked and throws ProtocolError, so random bytes never crash it.
//
//   rtde::PacketReader reader;
//   reader.feed(bytes, n);
//   while (auto packet = reader.next()) handle(*packet);
//   send(rtde::encodePacket(rtde::kSetupOutputs, payload));

#include <array>
#include <cstdint>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

namespace hyperservo::rtde {

class ProtocolError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

constexpr std::uint16_t kProtocolVersion = 2;
constexpr std::uint8_t kRequestProtocolVersion = 'V';
constexpr std::uint8_t kGetUrControlVersion = 'v';
constexpr std::uint8_t kTextMessage = 'M';
constexpr std::uint8_t kDataPackage = 'U';
constexpr std::uint8_t kSetupOutputs = 'O';
constexpr std::uint8_t kSetupInputs = 'I';
constexpr std::uint8_t kStart = 'S';
constexpr std::uint8_t kPause = 'P';
std::string packetTypeName(std::uint8_t type);

struct Packet {
  std::uint8_t type = 0;
  std::vector<std::uint8_t> payload;
};

std::vector<std::uint8_t> encodePacket(std::uint8_t type, const std::vector<std::uint8_t>& payload);

// Reassembles packets from a byte stream. A header whose size is below 3 or
// above the limit is a ProtocolError (the stream cannot be resynchronised).
class PacketReader {
 public:
  void feed(const std::uint8_t* data, std::size_t size);
  std::optional<Packet> next();
  void clear() { buffer_.clear(); }

 private:
  std::vector<std::uint8_t> buffer_;
};

// Big-endian payload writing and bounds-checked reading.
class Writer {
 public:
  Writer& u8(std::uint8_t value);
  Writer& u16(std::uint16_t value);
  Writer& u32(std::uint32_t value);
  Writer& u64(std::uint64_t value);
  Writer& i32(std::int32_t value);
  Writer& f64(double value);
  Writer& text(const std::string& value);       // raw, no length (recipes, type lists)
  Writer& shortText(const std::string& value);  // uint8 length, then the bytes
  const std::vector<std::uint8_t>& bytes() const { return bytes_; }

 private:
  std::vector<std::uint8_t> bytes_;
};

class Reader {
 public:
  // Keeps its own copy, so a reader of a temporary packet stays valid.
  Reader(std::vector<std::uint8_t> bytes, std::string what) : bytes_(std::move(bytes)), what_(std::move(what)) {}
  std::uint8_t u8();
  std::uint16_t u16();
  std::uint32_t u32();
  std::uint64_t u64();
  std::int32_t i32();
  double f64();
  std::string rest();       // the remaining bytes as text
  std::string shortText();  // uint8 length, then the bytes
  std::size_t remaining() const { return bytes_.size() - at_; }
  void expectEnd() const;

 private:
  void need(std::size_t count) const;
  std::vector<std::uint8_t> bytes_;
  std::string what_;
  std::size_t at_ = 0;
};

enum class ValueType { Bool, Uint8, Uint32, Uint64, Int32, Double, Vector3d, Vector6d, Vector6Int32, Vector6Uint32 };
std::optional<ValueType> parseValueType(const std::string& name);
std::string valueTypeName(ValueType type);
int valueCount(ValueType type);

// A value of any RTDE type, its numbers as doubles (exact for every
// variable we use: int32, uint32, doubles).
struct Value {
  ValueType type = ValueType::Double;
  std::array<double, 6> numbers{};
  double scalar() const { return numbers[0]; }
};
void writeValue(Writer& writer, const Value& value);
Value readValue(Reader& reader, ValueType type);

// The variables the controller offers, with their types (the subset of the
// UR manual's table that the driver and emulator use, registers included).
std::optional<ValueType> outputVariableType(const std::string& name);
std::optional<ValueType> inputVariableType(const std::string& name);

std::vector<std::string> splitList(const std::string& commaSeparated);
std::string joinList(const std::vector<std::string>& items);

// Messages both sides build and parse.
struct TextMessage {
  std::string message, source;
  std::uint8_t level = 3;  // 0 exception, 1 error, 2 warning, 3 info
};
std::vector<std::uint8_t> encodeTextMessage(const TextMessage& message);
TextMessage parseTextMessage(const Packet& packet);

struct DataPackage {
  std::uint8_t recipeId = 0;
  std::vector<Value> values;
};
std::vector<std::uint8_t> encodeDataPackage(const DataPackage& package);
DataPackage parseDataPackage(const Packet& packet, const std::vector<ValueType>& recipe);

}  // namespace hyperservo::rtde
