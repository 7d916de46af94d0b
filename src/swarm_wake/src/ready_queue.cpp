// The ready queue: which subscriptions and services have new data, told by the middleware.
//
// rcl's wait set costs every entity it holds at every wake-up: rmw_fastrtps attaches a
// condition to each entity's listener and detaches it again, about 7 us per entity, so a
// container of 50 agents (650 entities) paid 4.3 ms per wake-up whatever woke it. Here each
// entity is given an rcl event callback once (rcl_subscription_set_on_new_message_callback,
// rcl_service_set_on_new_request_callback). The middleware calls it, from its own thread or,
// for a delivery inside the process, from the publisher's, with the number of new events; it
// files the entity's token once and wakes the waiter. A wake-up then costs a condition variable
// and the tokens that are ready, whatever the number of entities watched.
//
// The callback never takes the GIL: it touches only this file's state, under its own mutex.
// The state and the slots the callbacks point at are never freed: a callback may still be in
// flight on a middleware thread while Python forgets an entity or drops the queue, and a few
// bytes per entity watched in a process's life are the price of never reading freed memory.
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <chrono>
#include <condition_variable>
#include <cstdint>
#include <deque>
#include <mutex>
#include <stdexcept>
#include <string>
#include <vector>

#include "rcl/error_handling.h"
#include "rcl/service.h"
#include "rcl/subscription.h"

namespace py = pybind11;

namespace {

struct State;

struct Slot {
  State *state;
  int64_t token;
  bool live = true;    // false once forgotten: its events are ignored
  bool queued = false; // in State::ready now
};

struct State {
  std::mutex mutex;
  std::condition_variable cv;
  std::deque<Slot> slots;      // a deque: push_back keeps every slot's address
  std::vector<int64_t> ready;  // tokens with events since the last take, each once
  uint64_t events = 0;         // events told by the middleware, all slots [1]
  bool poked = false;
};

// Runs on a middleware thread: it must not throw (an exception escaping into rmw is a crash).
// `ready` never grows here: new_slot reserves room for every slot's token, and a token is in
// it at most once (queued), so the push_back cannot allocate. A failure of the mutex itself
// (std::system_error, never seen) loses this one event rather than the process.
void on_event(const void *user_data, size_t number_of_events) noexcept {
  auto *slot = static_cast<Slot *>(const_cast<void *>(user_data));
  State *s = slot->state;
  try {
    {
      std::lock_guard<std::mutex> lock(s->mutex);
      s->events += number_of_events;
      if (!slot->live || slot->queued) {
        return;
      }
      slot->queued = true;
      s->ready.push_back(slot->token);
    }
    s->cv.notify_one();
  } catch (...) {
  }
}

std::string rcl_failure(const char *what) {
  std::string msg = std::string(what) + ": " + rcl_get_error_string().str;
  rcl_reset_error();
  return msg;
}

class ReadyQueue {
 public:
  ReadyQueue() : s_(new State()) {}  // never deleted (see the file's comment)

  // Watch a subscription (its rcl_subscription_t *, rclpy's handle.pointer); its token.
  int64_t watch_subscription(uintptr_t pointer) {
    return watch(pointer, rcl_subscription_set_on_new_message_callback,
                 "rcl_subscription_set_on_new_message_callback");
  }

  // Watch a service (its rcl_service_t *); its token.
  int64_t watch_service(uintptr_t pointer) {
    return watch(pointer, rcl_service_set_on_new_request_callback,
                 "rcl_service_set_on_new_request_callback");
  }

  // Clear a live subscription's callback, then forget its token.
  void unwatch_subscription(uintptr_t pointer, int64_t token) {
    unwatch(pointer, token, rcl_subscription_set_on_new_message_callback,
            "rcl_subscription_set_on_new_message_callback");
  }

  // Clear a live service's callback, then forget its token.
  void unwatch_service(uintptr_t pointer, int64_t token) {
    unwatch(pointer, token, rcl_service_set_on_new_request_callback,
            "rcl_service_set_on_new_request_callback");
  }

  // Ignore a token's events from now on (its entity may already be destroyed: no rcl call).
  void forget(int64_t token) {
    std::lock_guard<std::mutex> lock(s_->mutex);
    if (token < 0 || token >= static_cast<int64_t>(s_->slots.size())) {
      throw std::out_of_range("unknown token " + std::to_string(token));
    }
    s_->slots[static_cast<size_t>(token)].live = false;
  }

  // The tokens that had events, each once, in the order they first did; waits up to
  // timeout_ns [ns] (0: do not wait) for one, with the GIL released.
  std::vector<int64_t> wait(int64_t timeout_ns) {
    std::vector<int64_t> out;
    {
      py::gil_scoped_release nogil;
      std::unique_lock<std::mutex> lock(s_->mutex);
      if (timeout_ns > 0) {
        s_->cv.wait_for(lock, std::chrono::nanoseconds(timeout_ns),
                        [this] { return !s_->ready.empty() || s_->poked; });
      }
      s_->poked = false;
      out.assign(s_->ready.begin(), s_->ready.end());  // copied: `ready` keeps its room
      s_->ready.clear();
      for (int64_t t : out) {
        s_->slots[static_cast<size_t>(t)].queued = false;
      }
    }
    return out;
  }

  // Wake a waiter now (it returns what is ready, maybe nothing).
  void poke() {
    {
      std::lock_guard<std::mutex> lock(s_->mutex);
      s_->poked = true;
    }
    s_->cv.notify_one();
  }

  uint64_t events() {
    std::lock_guard<std::mutex> lock(s_->mutex);
    return s_->events;
  }

  size_t watched() {
    std::lock_guard<std::mutex> lock(s_->mutex);
    size_t n = 0;
    for (const Slot &slot : s_->slots) {
      n += slot.live ? 1 : 0;
    }
    return n;
  }

 private:
  // rcl_subscription_set_on_new_message_callback or rcl_service_set_on_new_request_callback.
  template <typename Entity>
  using Setter = rcl_ret_t (*)(const Entity *, rcl_event_callback_t, const void *);

  // The entity is reported once at the watch, told or not. rmw_fastrtps (Jazzy,
  // SubListener::set_on_new_message_callback) reads the unread count before it stores the
  // callback, outside the lock its listener takes, so a sample arriving in between is
  // announced to nobody: a stream's next sample would announce it too, a latched one sent
  // once (the spill model's field before a run starts) would sit in the reader for good. The
  // waiter then takes from the entity once, which costs a take that may find nothing.
  template <typename Entity>
  int64_t watch(uintptr_t pointer, Setter<Entity> set, const char *what) {
    Slot *slot = new_slot();
    if (set(reinterpret_cast<const Entity *>(pointer), on_event, slot) != RCL_RET_OK) {
      forget(slot->token);
      throw std::runtime_error(rcl_failure(what));
    }
    {
      std::lock_guard<std::mutex> lock(s_->mutex);
      if (!slot->queued) {
        slot->queued = true;
        s_->ready.push_back(slot->token);
      }
    }
    s_->cv.notify_one();
    return slot->token;
  }

  template <typename Entity>
  void unwatch(uintptr_t pointer, int64_t token, Setter<Entity> set, const char *what) {
    rcl_ret_t ret = set(reinterpret_cast<const Entity *>(pointer), nullptr, nullptr);
    forget(token);
    if (ret != RCL_RET_OK) {
      throw std::runtime_error(rcl_failure(what));
    }
  }

  Slot *new_slot() {
    std::lock_guard<std::mutex> lock(s_->mutex);
    s_->slots.push_back(Slot{s_, static_cast<int64_t>(s_->slots.size())});
    s_->ready.reserve(s_->slots.size());  // on_event's push_back never allocates
    return &s_->slots.back();
  }

  State *s_;
};

}  // namespace

PYBIND11_MODULE(_ready_queue, m) {
  m.doc() = "Which subscriptions and services have new data, told by rcl's event callbacks.";
  py::class_<ReadyQueue>(m, "ReadyQueue")
      .def(py::init<>())
      .def("watch_subscription", &ReadyQueue::watch_subscription, py::arg("pointer"),
           "Watch an rcl subscription (rclpy's handle.pointer); its token.")
      .def("watch_service", &ReadyQueue::watch_service, py::arg("pointer"),
           "Watch an rcl service (rclpy's handle.pointer); its token.")
      .def("unwatch_subscription", &ReadyQueue::unwatch_subscription, py::arg("pointer"),
           py::arg("token"), "Clear a live subscription's callback and forget its token.")
      .def("unwatch_service", &ReadyQueue::unwatch_service, py::arg("pointer"), py::arg("token"),
           "Clear a live service's callback and forget its token.")
      .def("forget", &ReadyQueue::forget, py::arg("token"),
           "Ignore a token's events (its entity may be destroyed already).")
      .def("wait", &ReadyQueue::wait, py::arg("timeout_ns"),
           "The tokens with events, each once; waits up to timeout_ns [ns] for one.")
      .def("poke", &ReadyQueue::poke, "Wake the waiter now.")
      .def("events", &ReadyQueue::events, "Events told by the middleware so far [1].")
      .def("watched", &ReadyQueue::watched, "Tokens watched and not forgotten [1].");
}
