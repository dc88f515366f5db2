// Requests whose answers can arrive out of order (two in flight, the older answered last):
// only the newest request's answer counts.

/** Returned instead of an answer (or an error) that a newer request has made stale. */
export const STALE = Symbol("stale");

/**
 * `fn` (async) wrapped so that each call resolves to its answer only while no newer call was
 * made (nor `cancel()` called) since; else to STALE, whether it succeeded or failed.
 * @returns {((...args: any[]) => Promise<any>) & {cancel: () => void}}
 */
export function newestOnly(fn) {
  let seq = 0; // the number of the newest call
  const call = async (...args) => {
    const mine = ++seq;
    try {
      const answer = await fn(...args);
      return mine === seq ? answer : STALE;
    } catch (err) {
      if (mine === seq) throw err;
      return STALE;
    }
  };
  /** Make every call in flight stale (what they answer no longer applies). */
  call.cancel = () => {
    seq += 1;
  };
  return call;
}
