//! A fixed-capacity ring buffer: allocated once, full to its capacity, then each new item
//! overwrites the oldest. What the plots' history keeps its columns in, so an app left open for
//! an hour holds exactly what it held after a minute.

/// Items oldest first, at most [`Ring::capacity`] of them.
#[derive(Debug, Clone, PartialEq)]
pub struct Ring<T> {
    /// The storage, allocated at `capacity` up front; grows (within it) only until full.
    items: Vec<T>,
    /// Where the oldest item is, once the storage is full.
    head: usize,
    /// How many items are kept (≤ `items.len()`: a pop from the front leaves storage in place).
    len: usize,
    capacity: usize,
}

impl<T: Copy> Ring<T> {
    /// An empty ring for `capacity` items (at least one), allocated now.
    pub fn with_capacity(capacity: usize) -> Self {
        let capacity = capacity.max(1);
        Self {
            items: Vec::with_capacity(capacity),
            head: 0,
            len: 0,
            capacity,
        }
    }

    /// How many items it can hold.
    pub fn capacity(&self) -> usize {
        self.capacity
    }

    /// How many it holds.
    pub fn len(&self) -> usize {
        self.len
    }

    /// True when it holds none.
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    /// The bytes its storage takes on the heap.
    pub fn heap_bytes(&self) -> usize {
        self.items.capacity() * size_of::<T>()
    }

    /// Index into `items` of the `i`th item, oldest first.
    fn slot(&self, i: usize) -> usize {
        (self.head + i) % self.capacity
    }

    /// Adds `item` as the newest, overwriting the oldest when full.
    pub fn push(&mut self, item: T) {
        let at = self.slot(self.len);
        if at == self.items.len() {
            self.items.push(item);
        } else {
            self.items[at] = item;
        }
        if self.len == self.capacity {
            self.head = (self.head + 1) % self.capacity;
        } else {
            self.len += 1;
        }
    }

    /// Drops the oldest item.
    pub fn pop_front(&mut self) {
        if self.len > 0 {
            self.head = (self.head + 1) % self.capacity;
            self.len -= 1;
        }
    }

    /// Drops the newest item.
    pub fn pop_back(&mut self) {
        self.len = self.len.saturating_sub(1);
    }

    /// Forgets every item, keeping the storage.
    pub fn clear(&mut self) {
        self.head = 0;
        self.len = 0;
        self.items.clear();
    }

    /// The `i`th item, oldest first.
    pub fn get(&self, i: usize) -> Option<T> {
        (i < self.len).then(|| self.items[self.slot(i)])
    }

    /// The oldest item.
    pub fn first(&self) -> Option<T> {
        self.get(0)
    }

    /// The newest item.
    pub fn last(&self) -> Option<T> {
        self.len.checked_sub(1).and_then(|i| self.get(i))
    }

    /// The items, oldest first.
    pub fn iter(&self) -> impl DoubleEndedIterator<Item = T> + '_ {
        (0..self.len).map(|i| self.items[self.slot(i)])
    }

    /// The number of leading items for which `pred` holds, in a ring partitioned by it (all
    /// that hold first): a binary search.
    pub fn partition_point(&self, pred: impl Fn(T) -> bool) -> usize {
        let (mut lo, mut hi) = (0, self.len);
        while lo < hi {
            let mid = lo + (hi - lo) / 2;
            if pred(self.items[self.slot(mid)]) {
                lo = mid + 1;
            } else {
                hi = mid;
            }
        }
        lo
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn it_overwrites_the_oldest_and_never_grows() {
        let mut r = Ring::with_capacity(4);
        let bytes = r.heap_bytes();
        assert_eq!(bytes, 4 * size_of::<i32>());
        for i in 0..10 {
            r.push(i);
        }
        assert_eq!(r.iter().collect::<Vec<_>>(), [6, 7, 8, 9]);
        assert_eq!((r.first(), r.last(), r.len()), (Some(6), Some(9), 4));
        assert_eq!(r.heap_bytes(), bytes);
        r.pop_front();
        r.pop_back();
        assert_eq!(r.iter().collect::<Vec<_>>(), [7, 8]);
        r.push(10);
        r.push(11);
        r.push(12);
        assert_eq!(r.iter().collect::<Vec<_>>(), [8, 10, 11, 12]);
        assert_eq!(r.get(4), None);
        r.clear();
        assert!(r.is_empty() && r.last().is_none());
        r.push(1);
        assert_eq!(r.iter().collect::<Vec<_>>(), [1]);
        assert_eq!(r.heap_bytes(), bytes);
    }

    #[test]
    fn partition_point_finds_the_first_at_or_after() {
        let mut r = Ring::with_capacity(5);
        for i in 0..8 {
            r.push(i * 10);
        }
        // 30, 40, 50, 60, 70 across the wrap.
        assert_eq!(r.partition_point(|v| v < 45), 2);
        assert_eq!(r.partition_point(|v| v < 0), 0);
        assert_eq!(r.partition_point(|v| v < 100), 5);
    }
}
