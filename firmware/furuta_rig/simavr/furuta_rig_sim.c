/* furuta_rig_sim: run the compiled firmware (an ELF for the ATmega328P) under simavr with UART0 bridged to a
 * pseudo-terminal (simavr's uart_pty part), at the wall clock's pace, so that a host opens the printed pty path
 * as it would /dev/ttyACM0 (docs/hardware.md, "The firmware, run").
 *
 *   furuta_rig_sim FIRMWARE.elf      -> prints "pty /dev/pts/N" on stdout, runs until killed
 */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include <unistd.h>

#include "sim_avr.h"
#include "sim_elf.h"
#include "uart_pty.h"

static uart_pty_t uart;

static double now_s(void) {
  struct timespec ts;
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return ts.tv_sec + 1e-9 * ts.tv_nsec;
}

int main(int argc, char **argv) {
  if (argc != 2) {
    fprintf(stderr, "usage: %s FIRMWARE.elf\n", argv[0]);
    return 2;
  }
  elf_firmware_t fw;
  memset(&fw, 0, sizeof fw);
  if (elf_read_firmware(argv[1], &fw) != 0) {
    fprintf(stderr, "furuta_rig_sim: cannot read the firmware %s\n", argv[1]);
    return 1;
  }
  avr_t *avr = avr_make_mcu_by_name("atmega328p");
  if (!avr) {
    fprintf(stderr, "furuta_rig_sim: simavr has no atmega328p core\n");
    return 1;
  }
  avr_init(avr);
  avr->frequency = 16000000;
  avr_load_firmware(avr, &fw);
  uart_pty_init(avr, &uart);
  uart_pty_connect(&uart, '0');
  printf("pty %s\n", uart.port[0].slavename);
  fflush(stdout);
  /* pace the simulated clock to the wall clock: never more than 1 ms ahead */
  const double t0 = now_s();
  for (;;) {
    int state = avr_run(avr);
    if (state == cpu_Done || state == cpu_Crashed) {
      fprintf(stderr, "furuta_rig_sim: the firmware stopped (state %d)\n", state);
      return 1;
    }
    if ((avr->cycle & 0x3FFF) < 64) {
      double ahead = (double)avr->cycle / avr->frequency - (now_s() - t0);
      if (ahead > 1e-3) usleep((useconds_t)(ahead * 1e6));
    }
  }
}
