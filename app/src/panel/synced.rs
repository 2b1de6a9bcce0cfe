//! A field that shows the server's value, but keeps what the person typed until the server's value
//! changes. So a drag is not yanked back by the next state frame (60 a second, still carrying the
//! old value until the command lands), and once the server has taken a new value the field shows
//! it, whoever set it. A refused command calls [`Synced::forget`], and the field shows the
//! server's value again rather than the refused one.

/// A value the person edits and the server reports, in the panel's units.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Synced<T> {
    /// What the field shows and the person edits.
    pub value: T,
    /// The server's value when it was last taken in.
    seen: Option<T>,
}

impl<T: Copy + PartialEq> Synced<T> {
    /// A field showing `value` until the server says otherwise.
    pub fn new(value: T) -> Self {
        Self { value, seen: None }
    }

    /// Takes in the server's value: the field shows it when it differs from the last one seen.
    pub fn follow_value(&mut self, server: T) {
        if self.seen != Some(server) {
            self.value = server;
            self.seen = Some(server);
        }
    }

    /// Forgets the server's value, so the next one is shown whatever it is.
    pub fn forget(&mut self) {
        self.seen = None;
    }
}

impl Synced<f64> {
    /// [`Self::follow_value`] for a number; a non-finite one (a server bug) is not shown.
    pub fn follow(&mut self, server: f64) {
        if server.is_finite() {
            self.follow_value(server);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn edits_stay_until_the_server_changes() {
        let mut field = Synced::new(0.0);
        field.follow(0.3);
        assert_eq!(field.value, 0.3);
        field.value = 0.5;
        field.follow(0.3);
        assert_eq!(
            field.value, 0.5,
            "the same server value does not undo an edit"
        );
        field.follow(0.5);
        field.follow(0.7);
        assert_eq!(field.value, 0.7, "a new server value shows");
        field.value = 2.0;
        field.forget();
        field.follow(0.7);
        assert_eq!(field.value, 0.7, "refused: the server's value again");
        field.follow(f64::NAN);
        assert_eq!(field.value, 0.7);
    }
}
