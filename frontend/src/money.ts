/** £1.50 / $1.50: Prolific pays in GBP or USD (NATPROG_PROLIFIC_CURRENCY); every amount a
 * participant or experimenter sees goes through here, never a hard-coded symbol. */
export function money(amount: number | null | undefined, currency: string): string {
  if (amount === null || amount === undefined) return '?';
  const symbol = currency === 'GBP' ? '£' : currency === 'USD' ? '$' : `${currency} `;
  return `${symbol}${amount.toFixed(2)}`;
}
