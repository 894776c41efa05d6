// Box2D 2.4 times every b2World::Step and every island solve with b2Timer, only to fill
// b2Profile, which herdlab never reads. On this project's machines the clock behind
// b2Timer (gettimeofday) is a system call, and those timers cost more than the physics:
// measured, bench_trial's m=3, 5+5 world ran at 3,300 simulated s/s with them and 6,200
// without, with bit-identical results. So b2Timer is defined here as a no-op; the
// dynamic linker binds libbox2d's calls to these definitions (ELF interposition: the
// library exports b2Timer with default visibility and calls it through its PLT).
// tests/simcore/box2d_timer_test.cpp checks that the no-op is in effect.
#include <box2d/b2_timer.h>

b2Timer::b2Timer() {}
void b2Timer::Reset() {}
float b2Timer::GetMilliseconds() const { return 0.0f; }

namespace herdlab::detail {
// Referenced from world.cpp so that this object is always linked from the archive.
int box2dTimerDisabled() { return 1; }
}  // namespace herdlab::detail
