// Fuzz target for the RTDE parser: every packet type the driver or the
// emulator parses, on arbitrary bytes. Linked into the GoogleTest suite (a
// seeded run in CI) and, with clang, into libFuzzer:
//   clang++ -fsanitize=fuzzer,address -DHYPERSERVO_LIBFUZZER -Icore tests/fuzz/rtde_fuzz_target.cpp
//   core/robot/rtde_protocol.cpp
#include "robot/rtde_protocol.h"

namespace hyperservo::rtde {

void parseArbitraryBytes(const std::uint8_t* data, std::size_t size) {
  PacketReader reader;
  reader.feed(data, size);
  try {
    while (auto p = reader.next()) {
      try {
        switch (p->type) {
          case kTextMessage:
            parseTextMessage(*p);
            break;
          case kDataPackage:
            parseDataPackage(*p, {ValueType::Double, ValueType::Vector6d, ValueType::Int32, ValueType::Uint32});
            break;
          default: {
            Reader r(p->payload, "fuzz");
            if (r.remaining() >= 8) r.f64();
            splitList(r.rest());
          }
        }
      } catch (const ProtocolError&) {
      }
    }
  } catch (const ProtocolError&) {
  }
}

}  // namespace hyperservo::rtde

#ifdef HYPERSERVO_LIBFUZZER
extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  hyperservo::rtde::parseArbitraryBytes(data, size);
  return 0;
}
#endif
