"""The one leg order used everywhere: front-left, front-right, hind-left, hind-right."""
LEGS = ('FL', 'FR', 'HL', 'HR')
NUM_LEGS = len(LEGS)
