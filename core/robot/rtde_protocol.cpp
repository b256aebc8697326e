#include "robot/rtde_protocol.h"

#include <cstring>
#include <sstream>

namespace hyperservo::rtde {

namespace {
constexpr std::size_t kMaxPacket = 4096;  // the controller's recipes are limited to 2048 bytes of names
}

std::string packetTypeName(std::uint8_t type) {
  switch (type) {
    case kRequestProtocolVersion:
      return "REQUEST_PROTOCOL_VERSION";
    case kGetUrControlVersion:
      return "GET_URCONTROL_VERSION";
    case kTextMessage:
      return "TEXT_MESSAGE";
    case kDataPackage:
      return "DATA_PACKAGE";
    case kSetupOutputs:
      return "CONTROL_PACKAGE_SETUP_OUTPUTS";
    case kSetupInputs:
      return "CONTROL_PACKAGE_SETUP_INPUTS";
    case kStart:
      return "CONTROL_PACKAGE_START";
    case kPause:
      return "CONTROL_PACKAGE_PAUSE";
  }
  return "type " + std::to_string(type);
}

std::vector<std::uint8_t> encodePacket(std::uint8_t type, const std::vector<std::uint8_t>& payload) {
  if (payload.size() + 3 > 0xffff)
    throw ProtocolError("RTDE packet too large (" + std::to_string(payload.size()) + " bytes)");
  std::vector<std::uint8_t> out;
  const std::uint16_t size = static_cast<std::uint16_t>(payload.size() + 3);
  out.push_back(static_cast<std::uint8_t>(size >> 8));
  out.push_back(static_cast<std::uint8_t>(size & 0xff));
  out.push_back(type);
  out.insert(out.end(), payload.begin(), payload.end());
  return out;
}

void PacketReader::feed(const std::uint8_t* data, std::size_t size) {
  buffer_.insert(buffer_.end(), data, data + size);
}

std::optional<Packet> PacketReader::next() {
  if (buffer_.size() < 3) return std::nullopt;
  const std::size_t size = (static_cast<std::size_t>(buffer_[0]) << 8) | buffer_[1];
  if (size < 3 || size > kMaxPacket) {
    throw ProtocolError("RTDE packet header gives size " + std::to_string(size) + " (expected 3.." +
                        std::to_string(kMaxPacket) + ")");
  }
  if (buffer_.size() < size) return std::nullopt;
  Packet packet;
  packet.type = buffer_[2];
  packet.payload.assign(buffer_.begin() + 3, buffer_.begin() + static_cast<std::ptrdiff_t>(size));
  buffer_.erase(buffer_.begin(), buffer_.begin() + static_cast<std::ptrdiff_t>(size));
  return packet;
}

Writer& Writer::u8(std::uint8_t value) {
  bytes_.push_back(value);
  return *this;
}
Writer& Writer::u16(std::uint16_t value) {
  return u8(static_cast<std::uint8_t>(value >> 8)).u8(static_cast<std::uint8_t>(value));
}
Writer& Writer::u32(std::uint32_t value) {
  return u16(static_cast<std::uint16_t>(value >> 16)).u16(static_cast<std::uint16_t>(value));
}
Writer& Writer::u64(std::uint64_t value) {
  return u32(static_cast<std::uint32_t>(value >> 32)).u32(static_cast<std::uint32_t>(value));
}
Writer& Writer::i32(std::int32_t value) { return u32(static_cast<std::uint32_t>(value)); }
Writer& Writer::f64(double value) {
  std::uint64_t bits;
  std::memcpy(&bits, &value, sizeof bits);
  return u64(bits);
}
Writer& Writer::text(const std::string& value) {
  bytes_.insert(bytes_.end(), value.begin(), value.end());
  return *this;
}
Writer& Writer::shortText(const std::string& value) {
  const std::string cut = value.substr(0, 255);
  u8(static_cast<std::uint8_t>(cut.size()));
  return text(cut);
}

void Reader::need(std::size_t count) const {
  if (remaining() < count) {
    throw ProtocolError(what_ + ": truncated (needs " + std::to_string(count) + " more bytes at offset " +
                        std::to_string(at_) + ", has " + std::to_string(remaining()) + ")");
  }
}
std::uint8_t Reader::u8() {
  need(1);
  return bytes_[at_++];
}
std::uint16_t Reader::u16() {
  const std::uint16_t hi = u8();
  return static_cast<std::uint16_t>((hi << 8) | u8());
}
std::uint32_t Reader::u32() {
  const std::uint32_t hi = u16();
  return (hi << 16) | u16();
}
std::uint64_t Reader::u64() {
  const std::uint64_t hi = u32();
  return (hi << 32) | u32();
}
std::int32_t Reader::i32() { return static_cast<std::int32_t>(u32()); }
double Reader::f64() {
  const std::uint64_t bits = u64();
  double value;
  std::memcpy(&value, &bits, sizeof value);
  return value;
}
std::string Reader::rest() {
  std::string value(bytes_.begin() + static_cast<std::ptrdiff_t>(at_), bytes_.end());
  at_ = bytes_.size();
  return value;
}
std::string Reader::shortText() {
  const std::size_t length = u8();
  need(length);
  std::string value(bytes_.begin() + static_cast<std::ptrdiff_t>(at_),
                    bytes_.begin() + static_cast<std::ptrdiff_t>(at_ + length));
  at_ += length;
  return value;
}
void Reader::expectEnd() const {
  if (remaining() != 0) throw ProtocolError(what_ + ": " + std::to_string(remaining()) + " unexpected trailing bytes");
}

std::optional<ValueType> parseValueType(const std::string& name) {
  static const std::pair<const char*, ValueType> table[] = {{"BOOL", ValueType::Bool},
                                                            {"UINT8", ValueType::Uint8},
                                                            {"UINT32", ValueType::Uint32},
                                                            {"UINT64", ValueType::Uint64},
                                                            {"INT32", ValueType::Int32},
                                                            {"DOUBLE", ValueType::Double},
                                                            {"VECTOR3D", ValueType::Vector3d},
                                                            {"VECTOR6D", ValueType::Vector6d},
                                                            {"VECTOR6INT32", ValueType::Vector6Int32},
                                                            {"VECTOR6UINT32", ValueType::Vector6Uint32}};
  for (const auto& [n, t] : table)
    if (name == n) return t;
  return std::nullopt;
}

std::string valueTypeName(ValueType type) {
  switch (type) {
    case ValueType::Bool:
      return "BOOL";
    case ValueType::Uint8:
      return "UINT8";
    case ValueType::Uint32:
      return "UINT32";
    case ValueType::Uint64:
      return "UINT64";
    case ValueType::Int32:
      return "INT32";
    case ValueType::Double:
      return "DOUBLE";
    case ValueType::Vector3d:
      return "VECTOR3D";
    case ValueType::Vector6d:
      return "VECTOR6D";
    case ValueType::Vector6Int32:
      return "VECTOR6INT32";
    case ValueType::Vector6Uint32:
      return "VECTOR6UINT32";
  }
  return "?";
}

int valueCount(ValueType type) {
  switch (type) {
    case ValueType::Vector3d:
      return 3;
    case ValueType::Vector6d:
    case ValueType::Vector6Int32:
    case ValueType::Vector6Uint32:
      return 6;
    default:
      return 1;
  }
}

void writeValue(Writer& writer, const Value& value) {
  for (int i = 0; i < valueCount(value.type); ++i) {
    const double number = value.numbers[static_cast<std::size_t>(i)];
    switch (value.type) {
      case ValueType::Bool:
      case ValueType::Uint8:
        writer.u8(static_cast<std::uint8_t>(number));
        break;
      case ValueType::Uint32:
      case ValueType::Vector6Uint32:
        writer.u32(static_cast<std::uint32_t>(number));
        break;
      case ValueType::Uint64:
        writer.u64(static_cast<std::uint64_t>(number));
        break;
      case ValueType::Int32:
      case ValueType::Vector6Int32:
        writer.i32(static_cast<std::int32_t>(number));
        break;
      default:
        writer.f64(number);
    }
  }
}

Value readValue(Reader& reader, ValueType type) {
  Value value;
  value.type = type;
  for (int i = 0; i < valueCount(type); ++i) {
    double& number = value.numbers[static_cast<std::size_t>(i)];
    switch (type) {
      case ValueType::Bool:
      case ValueType::Uint8:
        number = reader.u8();
        break;
      case ValueType::Uint32:
      case ValueType::Vector6Uint32:
        number = reader.u32();
        break;
      case ValueType::Uint64:
        number = static_cast<double>(reader.u64());
        break;
      case ValueType::Int32:
      case ValueType::Vector6Int32:
        number = reader.i32();
        break;
      default:
        number = reader.f64();
    }
  }
  return value;
}

namespace {

// "prefix" followed by 0..47 (the general purpose registers).
bool isRegister(const std::string& name, const std::string& prefix) {
  if (name.compare(0, prefix.size(), prefix) != 0) return false;
  const std::string number = name.substr(prefix.size());
  if (number.empty() || number.size() > 2 || number.find_first_not_of("0123456789") != std::string::npos) return false;
  return std::stoi(number) <= 47;
}

}  // namespace

std::optional<ValueType> outputVariableType(const std::string& name) {
  static const std::pair<const char*, ValueType> table[] = {
      {"timestamp", ValueType::Double},         {"target_q", ValueType::Vector6d},
      {"actual_q", ValueType::Vector6d},        {"actual_qd", ValueType::Vector6d},
      {"actual_TCP_pose", ValueType::Vector6d}, {"actual_TCP_speed", ValueType::Vector6d},
      {"target_TCP_pose", ValueType::Vector6d}, {"robot_mode", ValueType::Int32},
      {"safety_mode", ValueType::Int32},        {"runtime_state", ValueType::Uint32},
      {"speed_scaling", ValueType::Double},     {"robot_status_bits", ValueType::Uint32},
      {"safety_status_bits", ValueType::Uint32}};
  for (const auto& [n, t] : table)
    if (name == n) return t;
  if (isRegister(name, "output_int_register_") || isRegister(name, "input_int_register_")) return ValueType::Int32;
  if (isRegister(name, "output_double_register_") || isRegister(name, "input_double_register_"))
    return ValueType::Double;
  if (isRegister(name, "output_bit_register_") || isRegister(name, "input_bit_register_")) return ValueType::Bool;
  return std::nullopt;
}

std::optional<ValueType> inputVariableType(const std::string& name) {
  if (isRegister(name, "input_int_register_")) return ValueType::Int32;
  if (isRegister(name, "input_double_register_")) return ValueType::Double;
  if (isRegister(name, "input_bit_register_")) return ValueType::Bool;
  if (name == "speed_slider_mask") return ValueType::Uint32;
  if (name == "speed_slider_fraction") return ValueType::Double;
  return std::nullopt;
}

std::vector<std::string> splitList(const std::string& commaSeparated) {
  std::vector<std::string> out;
  std::stringstream stream(commaSeparated);
  std::string item;
  while (std::getline(stream, item, ',')) out.push_back(item);
  return out;
}

std::string joinList(const std::vector<std::string>& items) {
  std::string out;
  for (std::size_t i = 0; i < items.size(); ++i) out += (i ? "," : "") + items[i];
  return out;
}

std::vector<std::uint8_t> encodeTextMessage(const TextMessage& message) {
  Writer writer;
  writer.shortText(message.message).shortText(message.source).u8(message.level);
  return encodePacket(kTextMessage, writer.bytes());
}

TextMessage parseTextMessage(const Packet& packet) {
  Reader reader(packet.payload, "RTDE TEXT_MESSAGE");
  TextMessage message;
  message.message = reader.shortText();
  message.source = reader.shortText();
  message.level = reader.u8();
  reader.expectEnd();
  return message;
}

std::vector<std::uint8_t> encodeDataPackage(const DataPackage& package) {
  Writer writer;
  writer.u8(package.recipeId);
  for (const Value& v : package.values) writeValue(writer, v);
  return encodePacket(kDataPackage, writer.bytes());
}

DataPackage parseDataPackage(const Packet& packet, const std::vector<ValueType>& recipe) {
  Reader reader(packet.payload, "RTDE DATA_PACKAGE");
  DataPackage package;
  package.recipeId = reader.u8();
  for (ValueType t : recipe) package.values.push_back(readValue(reader, t));
  reader.expectEnd();
  return package;
}

}  // namespace hyperservo::rtde
