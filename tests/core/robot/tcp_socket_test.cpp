// tcp_socket.cpp: a loopback listener and client: bytes both ways, a timeout
// that returns nothing, a closed peer, and a refused connection.
#include "robot/tcp_socket.h"

#include "robot/robot.h"

#include <gtest/gtest.h>

#include <thread>

namespace hyperservo {
namespace {

TEST(TcpSocket, BytesGoBothWaysOverLoopbackAndATimeoutReturnsNothing) {
  TcpListener listener("127.0.0.1", 0);
  ASSERT_GT(listener.port(), 0);
  TcpSocket server;
  std::thread accepting([&] { server = listener.accept(2.0); });
  TcpSocket client = TcpSocket::connectTo("127.0.0.1", listener.port(), 2.0);
  accepting.join();
  ASSERT_TRUE(client.valid());
  ASSERT_TRUE(server.valid());
  EXPECT_NE(server.peer().find("127.0.0.1"), std::string::npos);

  client.sendAll(std::string("speedl"));
  std::uint8_t buffer[64];
  std::size_t got = 0;
  while (got < 6) got += server.receiveSome(buffer + got, sizeof buffer - got, 1.0);
  EXPECT_EQ(std::string(reinterpret_cast<char*>(buffer), got), "speedl");
  server.sendAll(std::vector<std::uint8_t>{1, 2, 3});
  got = 0;
  while (got < 3) got += client.receiveSome(buffer + got, sizeof buffer - got, 1.0);
  EXPECT_EQ(buffer[2], 3);
  EXPECT_EQ(client.receiveSome(buffer, sizeof buffer, 0.05), 0u);  // nothing more: a timeout
}

TEST(TcpSocket, AClosedPeerAndARefusedConnectionAreErrors) {
  TcpListener listener("127.0.0.1", 0);
  TcpSocket server;
  std::thread accepting([&] { server = listener.accept(2.0); });
  TcpSocket client = TcpSocket::connectTo("127.0.0.1", listener.port(), 2.0);
  accepting.join();
  server.close();
  std::uint8_t buffer[8];
  EXPECT_ANY_THROW({
    for (int i = 0; i < 50; ++i) client.receiveSome(buffer, sizeof buffer, 0.05);
  });
  const int port = listener.port();
  listener.close();
  EXPECT_ANY_THROW(TcpSocket::connectTo("127.0.0.1", port, 0.5));
  EXPECT_FALSE(listener.accept(0.01).valid());
}

}  // namespace
}  // namespace hyperservo
