#pragma once
// Small blocking TCP helpers over POSIX sockets, with timeouts, for the UR
// driver and emulator. Errors are RobotError with the address in the message.
//
//   TcpSocket s = TcpSocket::connectTo("127.0.0.1", 30004, 2.0);
//   s.sendAll(bytes);
//   std::size_t n = s.receiveSome(buffer, sizeof buffer, 0.5);  // 0 on timeout

#include <cstdint>
#include <string>
#include <vector>

namespace hyperservo {

class TcpSocket {
 public:
  TcpSocket() = default;
  explicit TcpSocket(int fd, std::string peer) : fd_(fd), peer_(std::move(peer)) {}
  ~TcpSocket();
  TcpSocket(TcpSocket&& other) noexcept;
  TcpSocket& operator=(TcpSocket&& other) noexcept;
  TcpSocket(const TcpSocket&) = delete;
  TcpSocket& operator=(const TcpSocket&) = delete;

  static TcpSocket connectTo(const std::string& host, int port, double timeoutSeconds);
  bool valid() const { return fd_ >= 0; }
  void sendAll(const std::vector<std::uint8_t>& bytes);
  void sendAll(const std::string& text);
  // Waits up to timeoutSeconds; returns the bytes read, 0 on timeout. Throws
  // RobotError when the peer closed the connection or it failed.
  std::size_t receiveSome(std::uint8_t* buffer, std::size_t capacity, double timeoutSeconds);
  void close();
  // Unblocks a receive in another thread (shutdown, the descriptor stays).
  void shutdown();
  const std::string& peer() const { return peer_; }

 private:
  int fd_ = -1;
  std::string peer_;
};

class TcpListener {
 public:
  TcpListener(const std::string& host, int port);  // port 0: any free port
  ~TcpListener();
  TcpListener(const TcpListener&) = delete;
  TcpListener& operator=(const TcpListener&) = delete;
  int port() const { return port_; }
  // Waits up to timeoutSeconds; an invalid socket on timeout.
  TcpSocket accept(double timeoutSeconds);
  void close();

 private:
  int fd_ = -1;
  int port_ = 0;
  std::string address_;
};

}  // namespace hyperservo
