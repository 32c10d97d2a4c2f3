// TEST HOOK, not a feature: a C++ heap limit for forcing allocation failures.
//
// Replaces the global `operator new` / `operator delete` (every replaceable
// form: plain, array, nothrow, sized and align_val_t) of the whole process,
// so Manifold (linked statically) and OpenVDB and TBB (shared libraries,
// whose calls bind to the executable's definitions) allocate through here.
//
// Off unless the environment variable SWARMCAST_TEST_CXX_ALLOC_LIMIT is set:
//
//   <bytes>         the first C++ allocation that would take the C++ heap more
//                   than <bytes> past its size at start-up throws std::bad_alloc.
//                   Once: later allocations succeed, as after a single oversized
//                   request, so the engines can clean up and the process can go
//                   on to the next element. (Until then, nothrow forms past the
//                   limit return nullptr.) The hook says on stderr when it
//                   throws, and when it first returns nullptr.
//   <bytes>,always  every allocation past the limit fails, like a hard memory
//                   ceiling. OpenVDB 10 then can call std::terminate by itself:
//                   Tree::clear(), run by ~Tree(), allocates, and a tree dropped
//                   while a failed tool call cleans up (unwinding, or TBB
//                   destroying the bodies of a cancelled parallel_reduce)
//                   throws out of a noexcept destructor. No bridge can catch
//                   that; the test uses the first form.
//
// The heap size is live bytes (allocations minus frees, as malloc_usable_size
// counts them); start-up is when the executable's constructors run, after the
// shared libraries' static initialisers. Rust allocates with malloc directly
// and is never limited, so the process can still report the failure.
//
// Cost when the variable is not set: one relaxed atomic load per new/delete
// (the variable is read once, at the first allocation). Used by
// tests/engines.rs.
//
// Pairing: every form allocates with malloc or aligned_alloc and every delete
// frees with free, which glibc accepts for both; libstdc++'s own defaults do
// the same, so a pointer crossing between them is still freed correctly.
#include <malloc.h>
#include <unistd.h>

#include <atomic>
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <new>

namespace {

constexpr int kUnread = 0;
constexpr int kOff = 1;
constexpr int kOn = 2;

std::atomic<int> g_mode{kUnread};
std::atomic<uint64_t> g_limit{0};
// Live bytes, as malloc_usable_size counts them (signed: a free of memory
// that was not counted must not wrap it).
std::atomic<int64_t> g_live{0};
// Live bytes when the limit was armed; the limit is on growth past them.
std::atomic<int64_t> g_baseline{0};
std::atomic<bool> g_armed{false};
// Every allocation past the limit fails (",always"), or only the first.
std::atomic<bool> g_always{false};
std::atomic<bool> g_failed{false};

int read_mode() {
  const char* text = std::getenv("SWARMCAST_TEST_CXX_ALLOC_LIMIT");
  int mode = kOff;
  if (text != nullptr && *text != '\0') {
    char* end = nullptr;
    const unsigned long long limit = std::strtoull(text, &end, 10);
    const bool always = end != nullptr && std::strcmp(end, ",always") == 0;
    if (end != text && end != nullptr && (*end == '\0' || always)) {
      g_limit.store(limit, std::memory_order_relaxed);
      g_always.store(always, std::memory_order_relaxed);
      mode = kOn;
    } else {
      std::fputs("SWARMCAST_TEST_CXX_ALLOC_LIMIT is not <bytes> or <bytes>,always; ignored\n", stderr);
    }
  }
  // Threads racing here all compute the same answer.
  g_mode.store(mode, std::memory_order_release);
  return mode;
}

inline bool limited() {
  int mode = g_mode.load(std::memory_order_relaxed);
  if (mode == kOff) return false;
  if (mode == kUnread) mode = read_mode();
  return mode == kOn;
}

// Whether an allocation of `size` bytes is to fail (only once armed). Until
// the one std::bad_alloc, nothrow allocations past the limit fail too, without
// using up the once: their callers fall back by design (std::stable_sort's
// buffer, for one). After it, nothing fails (unless ",always").
inline bool refused(std::size_t size, bool nothrow) {
  if (!g_armed.load(std::memory_order_acquire)) return false;
  const bool always = g_always.load(std::memory_order_relaxed);
  if (!always && g_failed.load(std::memory_order_relaxed)) return false;
  const int64_t grown = g_live.load(std::memory_order_relaxed) - g_baseline.load(std::memory_order_relaxed);
  const uint64_t limit = g_limit.load(std::memory_order_relaxed);
  if (grown < 0 || static_cast<uint64_t>(grown) + size <= limit) return false;
  if (nothrow || always) return true;
  return !g_failed.exchange(true, std::memory_order_relaxed);  // the first one only
}

inline void counted(void* p) {
  if (p != nullptr) g_live.fetch_add(static_cast<int64_t>(malloc_usable_size(p)), std::memory_order_relaxed);
}

// Says on stderr, once for each kind, that the hook failed an allocation
// (write(2): no stdio buffer, no allocation), so a test knows the limit was
// reached.
void announce_failure(bool nothrow) {
  static std::atomic<bool> announced[2] = {{false}, {false}};
  if (announced[nothrow].exchange(true, std::memory_order_relaxed)) return;
  static const char kThrew[] = "SWARMCAST_TEST_CXX_ALLOC_LIMIT: throwing std::bad_alloc\n";
  static const char kNull[] = "SWARMCAST_TEST_CXX_ALLOC_LIMIT: returning nullptr from a nothrow new\n";
  const ssize_t ignored =
      nothrow ? write(STDERR_FILENO, kNull, sizeof kNull - 1) : write(STDERR_FILENO, kThrew, sizeof kThrew - 1);
  (void)ignored;
}

void* allocate(std::size_t size, std::size_t alignment, bool nothrow) {
  if (size == 0) size = 1;
  const bool limit = limited();
  if (limit && refused(size, nothrow)) {
    announce_failure(nothrow);
    return nullptr;
  }
  for (;;) {
    void* p;
    if (alignment <= alignof(std::max_align_t)) {
      p = std::malloc(size);
    } else {
      // aligned_alloc wants a size that is a multiple of the alignment.
      const std::size_t rounded = (size + alignment - 1) / alignment * alignment;
      p = std::aligned_alloc(alignment, rounded);
    }
    if (p != nullptr) {
      if (limit) counted(p);
      return p;
    }
    std::new_handler handler = std::get_new_handler();
    if (handler == nullptr) return nullptr;
    handler();
  }
}

void* allocate_or_throw(std::size_t size, std::size_t alignment) {
  void* p = allocate(size, alignment, false);
  if (p == nullptr) throw std::bad_alloc();
  return p;
}

void* allocate_or_null(std::size_t size, std::size_t alignment) noexcept {
  try {
    return allocate(size, alignment, true);
  } catch (...) {  // a new_handler may throw
    return nullptr;
  }
}

void release(void* p) noexcept {
  if (p == nullptr) return;
  if (limited()) g_live.fetch_sub(static_cast<int64_t>(malloc_usable_size(p)), std::memory_order_relaxed);
  std::free(p);
}

// Arms the limit once the shared libraries' static initialisers have run
// (theirs run before the executable's).
__attribute__((constructor)) void arm_limit() {
  if (!limited()) return;
  g_baseline.store(g_live.load(std::memory_order_relaxed), std::memory_order_relaxed);
  g_armed.store(true, std::memory_order_release);
}

constexpr std::size_t kPlain = alignof(std::max_align_t);

}  // namespace

void* operator new(std::size_t size) { return allocate_or_throw(size, kPlain); }
void* operator new[](std::size_t size) { return allocate_or_throw(size, kPlain); }
void* operator new(std::size_t size, const std::nothrow_t&) noexcept { return allocate_or_null(size, kPlain); }
void* operator new[](std::size_t size, const std::nothrow_t&) noexcept { return allocate_or_null(size, kPlain); }
void* operator new(std::size_t size, std::align_val_t al) {
  return allocate_or_throw(size, static_cast<std::size_t>(al));
}
void* operator new[](std::size_t size, std::align_val_t al) {
  return allocate_or_throw(size, static_cast<std::size_t>(al));
}
void* operator new(std::size_t size, std::align_val_t al, const std::nothrow_t&) noexcept {
  return allocate_or_null(size, static_cast<std::size_t>(al));
}
void* operator new[](std::size_t size, std::align_val_t al, const std::nothrow_t&) noexcept {
  return allocate_or_null(size, static_cast<std::size_t>(al));
}

void operator delete(void* p) noexcept { release(p); }
void operator delete[](void* p) noexcept { release(p); }
void operator delete(void* p, const std::nothrow_t&) noexcept { release(p); }
void operator delete[](void* p, const std::nothrow_t&) noexcept { release(p); }
void operator delete(void* p, std::size_t) noexcept { release(p); }
void operator delete[](void* p, std::size_t) noexcept { release(p); }
void operator delete(void* p, std::align_val_t) noexcept { release(p); }
void operator delete[](void* p, std::align_val_t) noexcept { release(p); }
void operator delete(void* p, std::align_val_t, const std::nothrow_t&) noexcept { release(p); }
void operator delete[](void* p, std::align_val_t, const std::nothrow_t&) noexcept { release(p); }
void operator delete(void* p, std::size_t, std::align_val_t) noexcept { release(p); }
void operator delete[](void* p, std::size_t, std::align_val_t) noexcept { release(p); }
