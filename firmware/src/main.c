/*
 * main.c: the board's main loop. It hands each frame the UART's interrupt has received to the
 * link whole (board_rx_frame), sends what the tick left to send (board_service), and sleeps until the next
 * interrupt; the 1 kHz tick and the
 * control step run in the Timer3 interrupt (periph.c). Here too are the platform functions board.h
 * asks for, and the identity read at boot.
 *
 * EEPROM (optional, a lab writes it with avrdude -U eeprom:w:...): bytes 0-3 the board_id reported
 * in HelloReply (little-endian; erased 0xFFFFFFFF reads as 0), byte 4 = 0xA5 marks a simulated
 * board (capability EMULATED; the HIL harness writes it, real boards leave it erased).
 */
#include <avr/eeprom.h>
#include <avr/interrupt.h>
#include <avr/io.h>
#include <avr/sleep.h>
#include <avr/wdt.h>

#include "board.h"
#include "periph.h"

#define EEPROM_BOARD_ID ((const uint32_t *)0)
#define EEPROM_EMULATED ((const uint8_t *)4)
#define EMULATED_MARK 0xA5u

/* MCUSR as found at reset, saved before anything clears it (and the watchdog stopped, which stays
 * on after a watchdog reset). */
static uint8_t reset_cause __attribute__((section(".noinit")));
void save_reset_cause(void) __attribute__((naked, used, section(".init3")));
void save_reset_cause(void)
{
    reset_cause = MCUSR;
    MCUSR = 0;
    wdt_disable();
}

/* ---- The platform functions of board.h ---------------------------------------------------- */

uint8_t board_port_write(const uint8_t *bytes, uint8_t len, uint8_t must)
{
    return periph_uart_write(bytes, len, must);
}

void board_port_pwm_off(void)
{
    periph_pwm_off();
}

void board_port_set_counts(const int32_t counts[3], uint8_t mask)
{
    periph_set_counts(counts, mask);
}

uint32_t board_port_time_us(void)
{
    return periph_time_us();
}

/* The main loop's sections against the tick hold back the tick alone, not every interrupt: a
 * Config takes about 870 cycles (54 us) to apply, and with interrupts off that long an encoder
 * turning faster than one count per 54 us (the robot dropping onto its stops) changed both
 * channels before its handler read them: fault ENCODER and a count lost. */
void board_port_lock(void)
{
    periph_tick_hold();
}

void board_port_unlock(void)
{
    periph_tick_release();
}

/* ---- Main loop ---------------------------------------------------------------------------- */

int main(void)
{
    board_identity id;
    uint32_t board_id = eeprom_read_dword(EEPROM_BOARD_ID);
    id.board_id = board_id == 0xFFFFFFFFu ? 0u : board_id;
    id.capabilities = (uint16_t)(DL_CAP_PWM | DL_CAP_JOINT_PID | DL_CAP_CURRENT_LIMIT);
    if (eeprom_read_byte(EEPROM_EMULATED) == EMULATED_MARK) {
        id.capabilities |= DL_CAP_EMULATED;
    }
    id.reset_cause = reset_cause;

    periph_init();
    board_init(&id);
    set_sleep_mode(SLEEP_MODE_IDLE);
    /* The hardware watchdog resets the board (all pins inputs: bridges off) if this
     * loop ever stops running; it runs at least once a millisecond, woken by the tick. */
    wdt_enable(WDTO_120MS);
    sei();

    /* Ends whatever partial frame the PC's side holds (section 3). */
    static const uint8_t delimiter = 0x00;
    periph_uart_write(&delimiter, 1, 1);

    static uint8_t frame[DL_MAX_ENCODED];
    for (;;) {
        wdt_reset();
        if (periph_rx_due) {
            uint8_t oversize;
            uint8_t len = periph_uart_frame(frame, sizeof frame, &oversize);
            if (len) {
                board_rx_frame(frame, len);
            }
            if (oversize) {
                board_rx_dropped(oversize);
            }
        }
        if (board_due) {
            board_service();
        }

        cli();
        if (!periph_rx_due && !board_due) {
            sleep_enable();
            sei(); /* the instruction after sei runs before any interrupt: no wake-up is lost */
            sleep_cpu();
            sleep_disable();
        }
        sei();
    }
}
