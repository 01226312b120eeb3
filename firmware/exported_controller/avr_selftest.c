/* The export's self-test on an ATmega328P (make selftest; run under simavr or on an Uno): replays the test vectors
 * of <prefix>_test.c (`furutalab export ... --vectors N`; about 12 B per vector of RAM on AVR, so N <= 100 or so) and
 * prints the verdict on the UART (9600 baud on a real board is not set up here: simavr needs no baud rate), then
 * sleeps with interrupts off, which ends a simavr run. */
#include <avr/interrupt.h>
#include <avr/io.h>
#include <avr/sleep.h>
#include <stdio.h>
#include "furuta_ctrl.h"

extern double furuta_ctrl_test_max_error;

static int uart_put(char c, FILE *f)
{
    (void)f;
    while (!(UCSR0A & _BV(UDRE0))) {
    }
    UDR0 = c;
    return 0;
}

static FILE uart = FDEV_SETUP_STREAM(uart_put, NULL, _FDEV_SETUP_WRITE);

int main(void)
{
    int bad;
    UCSR0B = _BV(TXEN0);
    stdout = &uart;
    bad = furuta_ctrl_selftest();
    printf("selftest: %d mismatches, largest difference %ld nN m\n", bad, (long)(furuta_ctrl_test_max_error * 1e9));
    cli();
    sleep_cpu();
    return 0;
}
