# Object set 'seen' of bench.objects.OBJECT_SETS: the 16 DexYCB objects used for training.
name: seen
