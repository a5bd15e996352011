"""A demonstration generator: the teacher, the robot that follows the suit, and the sensors.

It reproduces what made the thesis hard (chapters 2, 4, 6): 120 Hz potentiometer-quantised
joints, commanded angles (`action`) that differ from measured ones (`observation.state`: lag,
velocity limit, a button that stops the hand while the command keeps pushing), ~60 Hz 10-bit
tactile data with wavering contact, ~10 Hz vision with up to 0.5 in of noise, human timing
variability, varying dwells and hesitations that create false markers, and a teacher whose
motion has an absolute-frame part (leaving rest the same way every time) and an object-frame
part (approach and contact).

Only evaluation code may read what it writes to `meta/ground_truth.parquet`.
"""
