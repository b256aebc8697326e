// rtde_protocol.cpp: RTDE packets big-endian and reassembled from any split,
// truncated payloads refused, the variables the driver uses, and fuzzed bytes.
#include "robot/rtde_protocol.h"

#include <gtest/gtest.h>

#include <random>

namespace hyperservo::rtde {

// The fuzz target (also built for libFuzzer, tests/fuzz): whatever the bytes,
// parsing throws ProtocolError or succeeds, and never reads out of bounds.
void parseArbitraryBytes(const std::uint8_t* data, std::size_t size);

namespace {

TEST(Rtde, PacketsAreBigEndianWithTheHeaderInTheSize) {
  Writer w;
  w.u16(2);
  const std::vector<std::uint8_t> bytes = encodePacket(kRequestProtocolVersion, w.bytes());
  const std::vector<std::uint8_t> expected = {0x00, 0x05, 'V', 0x00, 0x02};
  EXPECT_EQ(bytes, expected);
}

TEST(Rtde, ReaderReassemblesPacketsSplitAnywhere) {
  DataPackage d;
  d.recipeId = 3;
  Value t;
  t.type = ValueType::Double;
  t.numbers[0] = 12.5;
  Value q;
  q.type = ValueType::Vector6d;
  q.numbers = {1, 2, 3, 4, 5, 6};
  Value mode;
  mode.type = ValueType::Int32;
  mode.numbers[0] = -1;
  d.values = {t, q, mode};
  std::vector<std::uint8_t> stream = encodeDataPackage(d);
  const std::vector<std::uint8_t> second = encodeTextMessage({"hello", "test", 2});
  stream.insert(stream.end(), second.begin(), second.end());
  for (std::size_t cut = 0; cut <= stream.size(); ++cut) {
    PacketReader reader;
    reader.feed(stream.data(), cut);
    std::vector<Packet> got;
    while (auto p = reader.next()) got.push_back(*p);
    reader.feed(stream.data() + cut, stream.size() - cut);
    while (auto p = reader.next()) got.push_back(*p);
    ASSERT_EQ(got.size(), 2u) << "cut at " << cut;
    const DataPackage back = parseDataPackage(got[0], {ValueType::Double, ValueType::Vector6d, ValueType::Int32});
    EXPECT_EQ(back.recipeId, 3);
    EXPECT_EQ(back.values[0].scalar(), 12.5);
    EXPECT_EQ(back.values[1].numbers[5], 6.0);
    EXPECT_EQ(back.values[2].scalar(), -1.0);
    EXPECT_EQ(parseTextMessage(got[1]).message, "hello");
  }
}

TEST(Rtde, TruncatedPayloadsAreProtocolErrors) {
  Packet p;
  p.type = kDataPackage;
  p.payload = {1, 0x40, 0x29};  // recipe 1, then 2 of a double's 8 bytes
  EXPECT_THROW(parseDataPackage(p, {ValueType::Double}), ProtocolError);
  p.payload = {1, 0, 0, 0, 0, 0, 0, 0, 0, 7};  // one byte too many
  EXPECT_THROW(parseDataPackage(p, {ValueType::Double}), ProtocolError);
  PacketReader reader;
  const std::uint8_t badHeader[] = {0x00, 0x01, 'U'};
  reader.feed(badHeader, 3);
  EXPECT_THROW(reader.next(), ProtocolError);
}

TEST(Rtde, KnowsTheVariablesTheDriverUsesAndRefusesOthers) {
  EXPECT_EQ(outputVariableType("actual_TCP_pose"), ValueType::Vector6d);
  EXPECT_EQ(outputVariableType("runtime_state"), ValueType::Uint32);
  EXPECT_EQ(outputVariableType("output_int_register_47"), ValueType::Int32);
  EXPECT_FALSE(outputVariableType("output_int_register_48").has_value());
  EXPECT_FALSE(outputVariableType("actual_tcp_pose").has_value());  // names are case-sensitive
  EXPECT_EQ(inputVariableType("input_double_register_24"), ValueType::Double);
  EXPECT_FALSE(inputVariableType("actual_q").has_value());
}

TEST(Rtde, RandomAndTruncatedBytesNeverCrashTheParser) {
  std::mt19937 random(7);
  std::vector<std::vector<std::uint8_t>> seeds;
  {
    Writer w;
    w.f64(125).text("timestamp,actual_q");
    seeds.push_back(encodePacket(kSetupOutputs, w.bytes()));
    seeds.push_back(encodeTextMessage({"message", "source", 1}));
    DataPackage d;
    d.recipeId = 1;
    Value v;
    v.type = ValueType::Vector6d;
    d.values = {v, v};
    seeds.push_back(encodeDataPackage(d));
  }
  for (int iteration = 0; iteration < 20000; ++iteration) {
    std::vector<std::uint8_t> bytes = seeds[static_cast<std::size_t>(iteration) % seeds.size()];
    switch (iteration % 3) {
      case 0:
        bytes.resize(random() % (bytes.size() + 1));
        break;  // truncated
      case 1:
        bytes[random() % bytes.size()] = static_cast<std::uint8_t>(random());
        break;    // flipped
      default: {  // random
        bytes.resize(random() % 64);
        for (auto& b : bytes) b = static_cast<std::uint8_t>(random());
      }
    }
    parseArbitraryBytes(bytes.data(), bytes.size());
  }
  SUCCEED();
}

}  // namespace
}  // namespace hyperservo::rtde
