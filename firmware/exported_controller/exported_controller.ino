// Run a controller exported by `furutalab export` on a microcontroller at 1 kHz from a timer.
//
//   furutalab export --controller ofsmc_do --rig paper-rig --swingup --precision float32 --out firmware/exported_controller
//
// copies furuta_ctrl.h / furuta_ctrl.c next to this sketch (the Arduino IDE compiles .c files in the sketch folder).
// Wire the arm and pendulum encoders (quadrature, COUNTS_PER_REV each) and a torque (current-mode) driver whose
// command is a signed PWM duty. The sign and zero conventions are furutalab's: theta and phi in rad,
// phi = 0 upright, zero the pendulum encoder with the pendulum hanging at rest (phi = pi there), and +u turns
// the arm towards +theta. Board support: IntervalTimer is the Teensy's; on other boards use their timer library.

extern "C" {
#include "furuta_ctrl.h"
}
#include <Encoder.h>  // PJRC's quadrature encoder library

static const float COUNTS_PER_REV = 4096.0f;
static const float TORQUE_PER_DUTY = 4.0f / 255.0f;  // [N m] at full PWM: the driver's calibration
static const int PIN_PWM = 9, PIN_DIR = 8;

static Encoder arm(2, 3), pend(4, 5);
static furuta_ctrl_state ctrl;
static IntervalTimer tick;
static volatile bool due = false;
static volatile unsigned long misses = 0;

static void on_tick() {
  if (due) misses++;  // the previous sample is still running: count it, keep the fixed rate
  due = true;
}

static void apply_torque(float u) {
  float duty = u / TORQUE_PER_DUTY;
  if (duty > 255.0f) duty = 255.0f;
  if (duty < -255.0f) duty = -255.0f;
  digitalWrite(PIN_DIR, duty >= 0.0f ? HIGH : LOW);
  analogWrite(PIN_PWM, (int)(duty >= 0.0f ? duty : -duty));
}

void setup() {
  pinMode(PIN_PWM, OUTPUT);
  pinMode(PIN_DIR, OUTPUT);
  apply_torque(0.0f);
  arm.write(0);
  pend.write(0);  // the pendulum hangs at rest now
  furuta_ctrl_init(&ctrl);
  tick.begin(on_tick, (unsigned long)(FURUTA_CTRL_DT * 1e6f));
}

void loop() {
  static unsigned long k = 0;
  if (!due) return;
  due = false;
  furuta_ctrl_real y[FURUTA_CTRL_NY], u[FURUTA_CTRL_NU];
  y[0] = 2.0f * (float)M_PI * (float)arm.read() / COUNTS_PER_REV;
  y[1] = (float)M_PI + 2.0f * (float)M_PI * (float)pend.read() / COUNTS_PER_REV;  // phi = pi hanging
  furuta_ctrl_step(&ctrl, (furuta_ctrl_real)(k * FURUTA_CTRL_DT), y, u);
  apply_torque((float)u[0]);
  k++;
}
