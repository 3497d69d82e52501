#include "session.hpp"

#include <cstdio>

#include "log.hpp"

namespace imufuse::daemon {

namespace asio = boost::asio;

Session::Session(Socket socket, SessionHost& host, PeerCredentials peer, std::size_t queue_depth,
                 std::chrono::nanoseconds idle_timeout)
    : socket_(std::move(socket)),
      host_(host),
      peer_(peer),
      queue_depth_(queue_depth),
      budget_timer_(socket_.get_executor()),
      idle_timeout_(idle_timeout),
      idle_timer_(socket_.get_executor()) {
  // write_some() must never block the I/O thread: see write_next().
  boost::system::error_code ec;
  socket_.non_blocking(true, ec);
  if (ec) {
    log_warning("client socket: cannot make it non-blocking (%s); closing it", ec.message().c_str());
    close();
  }
}

void Session::start() {
  if (!open_) return;
  std::string line;
  codec::encode_version(host_.version(), line);
  enqueue(std::move(line), false);
  last_command_ns_ = steady_now_ns();
  arm_idle_timer(last_command_ns_ + idle_timeout_.count());
  read();
}

void Session::close() {
  if (!open_) return;
  open_ = false;
  budget_timer_.cancel();
  idle_timer_.cancel();
  boost::system::error_code ec;
  socket_.shutdown(Socket::shutdown_both, ec);
  socket_.close(ec);
}

void Session::close_after_flush() {
  if (!closing_after_write_) {
    closing_after_write_ = true;
    // A client that does not read gets the idle timeout to take what is left.
    closing_since_ns_ = steady_now_ns();
    arm_idle_timer(closing_since_ns_ + idle_timeout_.count());
  }
  if (!writing_ && !corked_) write_next();  // closes once the queue is empty
}

void Session::arm_idle_timer(std::int64_t deadline_ns) {
  if (idle_timeout_.count() <= 0 || idle_timer_armed_ || !open_) return;
  idle_timer_armed_ = true;
  idle_timer_.expires_at(std::chrono::steady_clock::time_point(std::chrono::nanoseconds(deadline_ns)));
  idle_timer_.async_wait([this, self = shared_from_this()](boost::system::error_code ec) {
    idle_timer_armed_ = false;
    if (!ec && open_) on_idle_timer();
  });
}

void Session::on_idle_timer() {
  const std::int64_t now = steady_now_ns(), timeout = idle_timeout_.count();
  if (closing_after_write_) {
    if (now - closing_since_ns_ >= timeout) close();
    else arm_idle_timer(closing_since_ns_ + timeout);
    return;
  }
  if (watching_) return;  // an unwatch arms it again
  // Commands it sent that wait in the server (the command budget, or its
  // replies it has not read) are not silence.
  if (!reading_) last_command_ns_ = now;
  if (now - last_command_ns_ < timeout) {
    arm_idle_timer(last_command_ns_ + timeout);
    return;
  }
  char why[160];
  std::snprintf(why, sizeof why,
                "idle: no command and no watch for %g s (socket.idle_timeout); closing the connection",
                std::chrono::duration<double>(idle_timeout_).count());
  std::string msg;
  codec::encode_error(why, msg);
  send_json(std::move(msg));
  log_debug("closed an idle client: pid %d uid %u", static_cast<int>(peer_.pid), static_cast<unsigned>(peer_.uid));
  close_after_flush();
}

void Session::uncork() {
  if (--corked_ == 0 && !writing_) write_next();
}

void Session::read() {
  auto self = shared_from_this();
  reading_ = true;
  socket_.async_read_some(asio::buffer(read_buf_), [this, self](boost::system::error_code ec, std::size_t n) {
    reading_ = false;
    if (ec == asio::error::eof && open_) {
      // The client shut down its side (socat and nc do at the end of their
      // input). A watch goes on until it closes the socket; otherwise the
      // replies go out first.
      if (!watching_) close_after_flush();
      return;
    }
    if (ec || !open_) {
      close();
      return;
    }
    splitter_.feed(std::string_view(read_buf_.data(), n));
    pump();
  });
}

void Session::pump() {
  cork();  // the replies to this burst go out in one write
  pump_lines();
  uncork();
}

void Session::pump_lines() {
  std::string_view line;
  for (;;) {
    if (unwritten_replies() >= kMaxUnreadReplies) {
      waiting_for_replies_ = true;  // write_next() calls back once they drain
      return;
    }
    const std::int64_t now = steady_now_ns();
    if (!budget_.available(now)) {
      budget_timer_.expires_after(budget_.wait(now));
      budget_timer_.async_wait([this, self = shared_from_this()](boost::system::error_code ec) {
        if (!ec && open_) pump();
      });
      return;
    }
    auto st = splitter_.next(line);
    if (st == codec::LineSplitter::Status::Incomplete) break;
    if (st == codec::LineSplitter::Status::Overflow) {
      std::string msg;
      codec::encode_error("line longer than 4096 bytes; closing the connection", msg);
      send_json(std::move(msg));
      close_after_flush();
      return;  // no more reads: the connection ends once the error is out
    }
    budget_.spend();
    last_command_ns_ = now;
    handle_line(line);
    if (!open_) return;
  }
  read();
}

void Session::resume_if_drained() {
  if (!waiting_for_replies_ || !open_ || closing_after_write_ || unwritten_replies() > kMaxUnreadReplies / 2)
    return;
  waiting_for_replies_ = false;
  pump();
}

void Session::handle_line(std::string_view line) {
  codec::Command cmd = codec::parse_command(line);
  std::string out;
  if (auto* e = std::get_if<codec::CommandError>(&cmd)) {
    codec::encode_error(e->message, out);
  } else if (std::string why = host_.unavailable();
             !why.empty() && !std::holds_alternative<codec::VersionCommand>(cmd)) {
    codec::encode_error(why, out);
  } else if (auto* w = std::get_if<codec::WatchCommand>(&cmd)) {
    codec::encode_watch_ack(*w, out);
    send_json(std::move(out));  // the ack goes out in the old format, before any frame
    watch_ = *w;
    watching_ = true;
    counter_ = 0;
    return;
  } else if (std::holds_alternative<codec::UnwatchCommand>(cmd)) {
    codec::encode_unwatch_ack(out);
    send_json(std::move(out));
    watching_ = false;
    watch_ = {};
    arm_idle_timer(last_command_ns_ + idle_timeout_.count());
    return;
  } else if (std::holds_alternative<codec::StatusCommand>(cmd)) {
    codec::StatusReport r = host_.status();
    codec::encode_status(r, out);
  } else if (std::holds_alternative<codec::GetCommand>(cmd)) {
    const OutputSample* s = host_.latest();
    if (!s) codec::encode_error("no sample yet", out);
    else codec::encode_sample_json(s->fused, nullptr, out);
  } else if (std::holds_alternative<codec::VersionCommand>(cmd)) {
    codec::encode_version(host_.version(), out);
  } else if (auto* set = std::get_if<codec::SetCommand>(&cmd)) {
    if (!peer_.admin) {
      codec::encode_error("permission denied: set needs uid 0 or the admin group", out);
      log_info("refused set from uid %u (pid %d): not an admin", static_cast<unsigned>(peer_.uid),
               static_cast<int>(peer_.pid));
    } else if (std::string why = host_.apply_set(*set); !why.empty()) {
      codec::encode_error(why, out);
    } else {
      codec::encode_set_ack(host_.settings(), out);
    }
  }
  send_json(std::move(out));
}

void Session::send_json(std::string line) {
  if (watching_ && watch_.format == codec::StreamFormat::Binary) {
    std::string frame;
    if (codec::encode_frame_json(line, frame)) {
      enqueue(std::move(frame), false);
      return;
    }
  }
  enqueue(std::move(line), false);
}

void Session::send_message(std::string line) { send_json(std::move(line)); }

void Session::deliver(SampleEncodings& sample, std::uint32_t global_decimate) {
  if (!open_ || !watching_ || closing_after_write_) return;
  const std::uint64_t every = static_cast<std::uint64_t>(watch_.decimate) * global_decimate;
  if (counter_++ % every != 0) return;
  enqueue(sample.get(watch_.format, watch_.raw), true);
}

void Session::enqueue(std::string msg, bool is_sample) {
  if (!open_) return;
  if (is_sample) {
    if (queued_samples_ >= queue_depth_) {
      // Drop the oldest queued sample, never a reply.
      for (auto it = queue_.begin(); it != queue_.end(); ++it)
        if (it->sample) {
          queue_.erase(it);
          --queued_samples_;
          ++dropped_pending_;
          ++dropped_total_;
          break;
        }
    }
    ++queued_samples_;
  } else {
    ++queued_replies_;
  }
  queue_.push_back({std::move(msg), is_sample});
  if (!writing_ && !corked_) write_next();
}

void Session::write_next() {
  for (;;) {
    if (queue_.empty() || !open_) {
      writing_ = false;
      if (closing_after_write_) close();
      else resume_if_drained();
      return;
    }
    if (dropped_pending_ > 0) {
      // Tell the client what it missed before the next thing it gets.
      std::string note;
      codec::encode_dropped(dropped_pending_, note);
      dropped_pending_ = 0;
      if (watch_.format == codec::StreamFormat::Binary) {
        std::string frame;
        codec::encode_frame_json(note, frame);
        note = std::move(frame);
      }
      queue_.push_front({std::move(note), false});
      ++queued_replies_;
    }
    // Everything pending goes out in one write: at 1 kHz and many clients this
    // is what keeps the syscall count and the kernel's per-message overhead down.
    in_flight_.clear();
    std::size_t replies = 0;
    while (!queue_.empty() && in_flight_.size() < kMaxWriteBytes) {
      Pending& p = queue_.front();
      if (p.sample) {
        --queued_samples_;
      } else {
        --queued_replies_;
        ++replies;
      }
      in_flight_ += p.bytes;
      queue_.pop_front();
    }
    // A client keeping up has room in its socket: write now, in this handler.
    // An async_write would post a completion per client per sample, and the
    // extra scheduler pass (one more epoll_wait each sample) is a measurable
    // share of the daemon's CPU. Only what does not fit goes asynchronous.
    boost::system::error_code ec;
    const std::size_t n = socket_.write_some(asio::buffer(in_flight_), ec);
    if (ec && ec != asio::error::would_block && ec != asio::error::try_again && ec != asio::error::interrupted) {
      close();
      return;
    }
    if (n == in_flight_.size()) continue;
    // Until this write completes its replies still count against the client.
    in_flight_replies_ = replies;
    writing_ = true;
    auto self = shared_from_this();
    asio::async_write(socket_, asio::buffer(in_flight_.data() + n, in_flight_.size() - n),
                      [this, self](boost::system::error_code e, std::size_t) {
                        in_flight_replies_ = 0;
                        if (e) {
                          close();
                          return;
                        }
                        write_next();
                      });
    resume_if_drained();
    return;
  }
}

}  // namespace imufuse::daemon
