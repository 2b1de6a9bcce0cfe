//! The board as the firmware wires it (`firmware/src/periph.c`, `docs/FIRMWARE.md`): which pins
//! the harness drives and reads, and the ATmega2560 registers it reads the PWM from (data-space
//! addresses from avr-libc's `iom2560.h`).

/// The simulated chip.
pub const MCU: &str = "atmega2560";
/// Its clock, Hz.
pub const F_CPU: u32 = 16_000_000;

/// One encoder's two channels.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct EncoderPins {
    /// Port letter.
    pub port: char,
    /// Channel A's bit.
    pub a: u8,
    /// Channel B's bit.
    pub b: u8,
}

/// Encoders 0, 1, 2: INT4/INT5 on PE4/PE5, INT0/INT1 on PD0/PD1, INT2/INT3 on PD2/PD3.
pub const ENCODERS: [EncoderPins; 3] = [
    EncoderPins {
        port: 'E',
        a: 4,
        b: 5,
    },
    EncoderPins {
        port: 'D',
        a: 0,
        b: 1,
    },
    EncoderPins {
        port: 'D',
        a: 2,
        b: 3,
    },
];

/// ADC channel of each current sensor.
pub const CURRENT_ADC: [u8; 3] = [0, 1, 2];
/// The ADC reference (AVcc), mV.
pub const ADC_REFERENCE_MV: u32 = 5000;

/// Direction pins: port A, IN_A = bit 2j, IN_B = bit 2j + 1.
pub const DIRECTION_PORT: char = 'A';
/// PWM outputs OC4A/OC4B/OC4C are PH3/PH4/PH5.
pub const PWM_PORT: char = 'H';
/// Their bits on port H.
pub const PWM_BITS: [u8; 3] = [3, 4, 5];

/// TCCR4A: COM4x1 connects OC4x (bits 7, 5, 3 for A, B, C).
pub const TCCR4A: u16 = 0xA0;
/// The COM4x1 bit of each output.
pub const COM_BITS: [u8; 3] = [7, 5, 3];
/// ICR4 (low byte): TOP of Timer4's fast PWM.
pub const ICR4: u16 = 0xA6;
/// OCR4A, OCR4B, OCR4C (low bytes).
pub const OCR4: [u16; 3] = [0xA8, 0xAA, 0xAC];

/// Interrupt vector numbers (iom2560.h `*_vect_num`).
pub mod vector {
    /// The 1 kHz tick (Timer3 compare A).
    pub const TICK: u8 = 32;
    /// UART0 receive complete.
    pub const USART0_RX: u8 = 25;
    /// Encoder 0's channel A (INT4).
    pub const INT4: u8 = 5;
    /// ADC conversion complete.
    pub const ADC: u8 = 29;
    /// Each encoder's two vectors (channel A, channel B): INT4/INT5, INT0/INT1, INT2/INT3.
    pub const ENCODERS: [[u8; 2]; 3] = [[5, 6], [1, 2], [3, 4]];
}

/// EEPROM: board_id (u32 LE) at 0, the EMULATED mark at 4 (`firmware/src/main.c`).
pub const EEPROM_BOARD_ID: u16 = 0;
/// Where the EMULATED mark goes.
pub const EEPROM_EMULATED: u16 = 4;
/// The mark.
pub const EMULATED_MARK: u8 = 0xA5;
/// The board_id the harness gives its board.
pub const HIL_BOARD_ID: u32 = 2560;
