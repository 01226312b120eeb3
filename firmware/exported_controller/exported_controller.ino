// Run a controller exported by `furutalab export` on a microcontroller at its sample rate, with the safety the
// Python hardware runner has: an enable pin and an arm switch, arm-angle and torque limits, a latched trip on a
// controller fault (NaN or infinite measurement or state, docs/codegen.md "Faults"), on missed deadlines and by a
// watchdog.
//
//   furutalab export --controller ofsmc_do --rig paper-rig --swingup --precision float32 --out firmware/exported_controller
//
// copies furuta_ctrl.h / furuta_ctrl.c next to this sketch (the Arduino IDE compiles .c files in the sketch folder;
// it builds with -std=gnu11 and contracts a*b+c into fused multiply-adds unless told not to: the generated source
// switches that off with a pragma for GCC and clang). On an AVR (Uno, Mega) only a float32 export without the
// disturbance observer fits: double is 32-bit there, and the generated code refuses to compile otherwise.
//
// Wiring: the arm and pendulum encoders (quadrature, COUNTS_PER_REV each), a torque (current-mode) driver whose
// command is a signed PWM duty with a direction pin and an enable input (PIN_ENABLE high = power stage on), and an
// arm switch to ground (PIN_ARM, closed = run). The sign and zero conventions are furutalab's: theta and phi in rad,
// continuous (never wrapped), phi = 0 upright; zero the pendulum encoder with the pendulum hanging at rest
// (phi = pi there), and +u turns the arm towards +theta.
//
// Running: power up with the pendulum hanging at rest and the arm switch open; close the switch to run. Any trip
// (arm beyond ARM_LIMIT, a controller fault, MAX_MISSES late samples in a row, the watchdog) switches the power
// stage off, lights the LED and latches: open the switch to re-arm (the controller is reset, the encoders are not).

extern "C" {
#include "furuta_ctrl.h"
}
#if defined(__AVR__)
#include <avr/interrupt.h>
#include <avr/wdt.h>
#else
#include <Encoder.h>  // PJRC's quadrature encoder library
#endif

static const float COUNTS_PER_REV = 4096.0f;
static const float TORQUE_PER_DUTY = 4.0f / 255.0f;  // [N m] at full PWM: the driver's calibration
static const float TORQUE_LIMIT = 4.0f;              // [N m], the motor's (the controller limits too)
static const float ARM_LIMIT = 2.5f;                 // [rad] |theta| beyond this trips
static const unsigned MAX_MISSES = 5;                // late samples in a row that trip
static const int PIN_PWM = 9, PIN_DIR = 8, PIN_ENABLE = 7, PIN_ARM = 6, PIN_LED = LED_BUILTIN;
static const unsigned long PERIOD_US = (unsigned long)(FURUTA_CTRL_DT * 1e6f + 0.5f);

enum Mode { DISARMED, RUNNING, TRIPPED };
enum Trip { TRIP_NONE, TRIP_ARM_LIMIT, TRIP_FAULT, TRIP_DEADLINE, TRIP_WATCHDOG };

#if defined(__AVR__)
// Quadrature decoding (x4) in interrupts, no library: the arm on INT0/INT1 (pins 2, 3), the pendulum on the
// pin-change interrupt of pins 4, 5 (PCINT20/21); each edge steps the count by the table of (last AB, new AB).
struct Quadrature {
  volatile long count;
  uint8_t last;
};
static Quadrature q_arm = {0, 0}, q_pend = {0, 0};
static const int8_t QDEC[16] = {0, -1, 1, 0, 1, 0, 0, -1, -1, 0, 0, 1, 0, 1, -1, 0};
static inline void quad_edge(Quadrature &q, uint8_t ab) {
  q.count += QDEC[(q.last << 2) | ab];
  q.last = ab;
}
static void arm_edge() { quad_edge(q_arm, (uint8_t)((PIND >> 2) & 3)); }
ISR(PCINT2_vect) { quad_edge(q_pend, (uint8_t)((PIND >> 4) & 3)); }
static long counts(Quadrature &q) {
  noInterrupts();
  long c = q.count;
  interrupts();
  return c;
}
static void encoders_begin() {
  for (int pin = 2; pin <= 5; pin++) pinMode(pin, INPUT_PULLUP);
  q_arm.last = (uint8_t)((PIND >> 2) & 3);
  q_pend.last = (uint8_t)((PIND >> 4) & 3);
  attachInterrupt(digitalPinToInterrupt(2), arm_edge, CHANGE);
  attachInterrupt(digitalPinToInterrupt(3), arm_edge, CHANGE);
  PCMSK2 |= _BV(PCINT20) | _BV(PCINT21);
  PCICR |= _BV(PCIE2);
}
static long arm_counts() { return counts(q_arm); }
static long pend_counts() { return counts(q_pend); }
#else
static Encoder arm(2, 3), pend(4, 5);
static void encoders_begin() {
  arm.write(0);
  pend.write(0);
}
static long arm_counts() { return arm.read(); }
static long pend_counts() { return pend.read(); }
#endif
static furuta_ctrl_state ctrl;
static volatile Mode mode = DISARMED;
static volatile Trip trip = TRIP_NONE;
static volatile bool due = false;
static volatile unsigned misses = 0;
static unsigned long k = 0;

static void power_off() {
  digitalWrite(PIN_ENABLE, LOW);  // first: the power stage
  analogWrite(PIN_PWM, 0);
}

static void do_trip(Trip why) {
  power_off();
  trip = why;
  mode = TRIPPED;
  digitalWrite(PIN_LED, HIGH);
}

static void apply_torque(float u) {
  if (!(u == u)) u = 0.0f;  // NaN: never reached (the controller latches a fault first), but never driven either
  if (u > TORQUE_LIMIT) u = TORQUE_LIMIT;
  if (u < -TORQUE_LIMIT) u = -TORQUE_LIMIT;
  float duty = u / TORQUE_PER_DUTY;
  if (duty > 255.0f) duty = 255.0f;
  if (duty < -255.0f) duty = -255.0f;
  digitalWrite(PIN_DIR, duty >= 0.0f ? HIGH : LOW);
  analogWrite(PIN_PWM, (int)(duty >= 0.0f ? duty : -duty));
}

#if defined(TEENSYDUINO)
// The sample clock is a timer interrupt; it is also the watchdog: a loop that has not taken the previous sample
// by the next-but-MAX_MISSES tick is stuck, and the interrupt switches the power stage off itself.
static IntervalTimer tick;
static void on_tick() {
  if (due && ++misses >= MAX_MISSES && mode == RUNNING) do_trip(TRIP_WATCHDOG);
  due = true;
}
static void clock_begin() { tick.begin(on_tick, PERIOD_US); }
static void clock_poll() {}
static void watchdog_kick() {}
#else
// Elsewhere: the sample clock polls micros(), and the AVR's hardware watchdog resets the board if the loop hangs
// (at reset PIN_ENABLE is an input: give the driver's enable input a pull-down, so that the stage is off).
static unsigned long next_us;
static void clock_begin() {
  next_us = micros() + PERIOD_US;
#if defined(__AVR__)
  wdt_enable(WDTO_30MS);
#endif
}
static void clock_poll() {
  long late = (long)(micros() - next_us);
  if (late < 0) return;
  if (due || late >= (long)PERIOD_US) misses++;  // the last sample not taken, or a whole period late
  due = true;
  next_us = late >= (long)PERIOD_US ? micros() + PERIOD_US : next_us + PERIOD_US;  // late: keep the period
}
static void watchdog_kick() {
#if defined(__AVR__)
  wdt_reset();
#endif
}
#endif

void setup() {
  pinMode(PIN_ENABLE, OUTPUT);
  power_off();
  pinMode(PIN_PWM, OUTPUT);
  pinMode(PIN_DIR, OUTPUT);
  pinMode(PIN_LED, OUTPUT);
  pinMode(PIN_ARM, INPUT_PULLUP);
  encoders_begin();  // zero: the pendulum hangs at rest now
  furuta_ctrl_init(&ctrl);
  clock_begin();
}

void loop() {
  clock_poll();
  watchdog_kick();
  bool armed = digitalRead(PIN_ARM) == LOW;
  if (mode == TRIPPED || !armed) {  // open the switch to clear a trip
    if (!armed && mode != DISARMED) {
      power_off();
      mode = DISARMED;
      trip = TRIP_NONE;
      digitalWrite(PIN_LED, LOW);
    }
    due = false;
    return;
  }
  if (mode == DISARMED) {  // the switch closed: start from a reset controller
    furuta_ctrl_reset(&ctrl);
    k = 0;
    misses = 0;
    mode = RUNNING;
    digitalWrite(PIN_ENABLE, HIGH);
  }
  if (!due) return;
  due = false;
  if (misses >= MAX_MISSES) {
    do_trip(TRIP_DEADLINE);
    return;
  }
  furuta_ctrl_real y[FURUTA_CTRL_NY], u[FURUTA_CTRL_NU];
  y[0] = 2.0f * (float)M_PI * (float)arm_counts() / COUNTS_PER_REV;
  y[1] = (float)M_PI + 2.0f * (float)M_PI * (float)pend_counts() / COUNTS_PER_REV;  // phi = pi hanging
  if (y[0] > ARM_LIMIT || y[0] < -ARM_LIMIT) {
    do_trip(TRIP_ARM_LIMIT);
    return;
  }
  if (furuta_ctrl_step(&ctrl, (furuta_ctrl_real)k * FURUTA_CTRL_DT, y, u) != FURUTA_CTRL_OK) {
    do_trip(TRIP_FAULT);  // latched in the controller too, until furuta_ctrl_reset
    return;
  }
  apply_torque((float)u[0]);
  misses = 0;
  k++;
}
